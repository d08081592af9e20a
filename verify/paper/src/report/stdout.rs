//! The summary the paper job prints on stdout: every line at most
//! [`WIDTH`] columns (long texts wrapped, with an indent), verdicts in words.

use std::f64::consts::PI;
use std::fmt::Write as _;

use super::e;
use crate::Results;
use crate::sim::GasMode;

/// The widest line, in characters.
pub const WIDTH: usize = 100;

/// `text` wrapped at spaces into lines of at most [`WIDTH`] characters, the
/// first starting with `first`, the others with `indent` (a word longer than
/// a line stays whole).
fn wrap(first: &str, indent: &str, text: &str) -> String {
    let mut out = String::new();
    let mut line = first.to_string();
    // Whether the next word goes right after the prefix (no space needed).
    let mut empty = first.is_empty() || first.ends_with(' ');
    for word in text.split(' ').filter(|w| !w.is_empty()) {
        if !empty && line.chars().count() + 1 + word.chars().count() > WIDTH {
            out.push_str(line.trim_end());
            out.push('\n');
            line = indent.to_string();
            empty = indent.is_empty() || indent.ends_with(' ');
        }
        if !empty {
            line.push(' ');
        }
        line.push_str(word);
        empty = false;
    }
    out.push_str(line.trim_end());
    out.push('\n');
    out
}

/// A label and its value: the label padded to [`LABEL`] columns, the value
/// wrapped under itself (a longer label gets a line of its own).
fn pair(s: &mut String, label: &str, value: &str) {
    let indent = " ".repeat(LABEL + 1);
    if label.chars().count() > LABEL {
        s.push_str(label);
        s.push('\n');
        s.push_str(&wrap(&indent, &indent, value));
    } else {
        s.push_str(&wrap(&format!("{label:<LABEL$} "), &indent, value));
    }
}

/// The width of the labels' column.
const LABEL: usize = 52;

/// The summary printed on stdout.
pub fn summary<P>(r: &Results<P>) -> String {
    let d = &r.design;
    let mut s = String::new();
    let _ = writeln!(s, "lagrangen paper: reproduction of the slider-crank paper");
    s.push_str(&wrap("output: ", "  ", &r.options.out.display().to_string()));
    s.push_str(&wrap("geometry:", "  ", &r.geometry.describe()));
    for c in &r.comparisons {
        pair(&mut s, &c.name, &format!("{:.7} here, {:.7} in the paper (another geometry: a comparison, not a check)", c.computed, c.paper));
    }
    let _ = writeln!(s, "\nprinted numbers (eqs. 17, 22, 23): computed on the derived A, then on the paper's rounded A");
    let _ = writeln!(s, "{:<12} {:>16} {:>12}  verdict", "entry", "computed", "printed");
    for (dc, d2) in r.digits.iter().zip(&r.digits_printed_a) {
        let _ = writeln!(s, "{:<12} {:>16.7} {:>12}  {}", dc.name, dc.computed, dc.printed, dc.verdict.describe());
        let _ = writeln!(s, "{:<12} {:>16.7} {:>12}  {}", "  printed A", d2.computed, "", d2.verdict.describe());
    }
    let _ = writeln!(s);
    let poles = d.lqr.closed_loop_poles.iter().map(|c| format!("{:.5}", c.re)).collect::<Vec<_>>().join(", ");
    let stable = if d.lqr.closed_loop_poles.iter().all(|c| c.re < 0.0) { "asymptotically stable" } else { "not asymptotically stable" };
    pair(&mut s, "closed-loop poles eig(A − BK) [1/s]", &format!("{poles}: {stable}"));
    pair(&mut s, "Riccati relative residual", &e(d.lqr.relative_residual));
    for x in &r.fig4 {
        let within = x.theta_min > -3.0 * PI / 4.0 && x.theta_max < -PI / 4.0;
        let how = if within { "within" } else { "leaves" };
        let gas = match (x.gas, x.sign < 0.0) {
            (GasMode::Torque, _) => "F_g as torque",
            (_, false) => "F_g on piston",
            (_, true) => "F_g reversed",
        };
        pair(&mut s, &format!("Fig. 4, {gas}: θ range over 0-10 s [rad]"), &format!("[{:.4}, {:.4}], {how} [-3π/4, -π/4]", x.theta_min, x.theta_max));
    }
    for v in &r.variants {
        let m = v.metrics;
        pair(&mut s, &format!("{}: max|e1| 0-10 s / 5-10 s [rad]", v.key), &format!("{:.4} / {:.3e}", m.max_e1_0_10, m.max_e1_5_10));
        pair(&mut s, &format!("{}: steady e1 mean ± amplitude [rad]", v.key), &format!("{:.3e} ± {:.3e}", m.steady_mean_e1, m.steady_amp_e1));
        pair(&mut s, &format!("{}: steady peak max|e1| [rad]", v.key), &format!("{:.3e}", m.steady_peak_e1));
    }
    let mut convention = "";
    for st in &r.stiff {
        if st.convention != convention {
            convention = &st.convention;
            s.push_str(&wrap("stiffness, ", "  ", &format!("{convention}:")));
        }
        pair(&mut s, &format!("  {}", st.method), &format!("{} RHS, {} Jacobians, {:.1} ms", st.run.stats.rhs_evals, st.run.stats.jacobian_evals, st.run.wall.as_secs_f64() * 1e3));
    }
    pair(&mut s, "parametric sweep runs", &r.sweep.runs.to_string());
    s.push_str("beyond the paper, Fig. 6's task: steady peak |e1| [rad], nominal / with F_g; better on:\n");
    s.push_str("  the Monte Carlo plants (±10 %) on which the law beats the paper's LQR\n");
    for c in &r.controllers.entries {
        let better = if c.monte_carlo_better_fraction.is_finite() { format!("; better on {:.0}% of {} plants", 100.0 * c.monte_carlo_better_fraction, r.controllers.plants) } else { String::new() };
        pair(&mut s, &format!("  {}", c.law.name()), &format!("{:.3e} / {:.3e}{better}", c.nominal.steady_peak_e1, c.with_gas.steady_peak_e1));
    }
    let passed = r.checks.iter().filter(|c| c.passed).count();
    let _ = writeln!(s, "checks: {passed}/{} passed", r.checks.len());
    for c in &r.checks {
        s.push_str(&wrap(&format!("  [{}]", if c.passed { "PASS" } else { "FAIL" }), "         ", &format!("{} — {}", c.name, c.detail)));
    }
    let total: f64 = r.timings.iter().map(|(_, d)| d.as_secs_f64()).sum();
    let _ = writeln!(s, "total time {total:.1} s");
    s.push_str(&wrap("report: ", "  ", &r.options.out.join("report.html").display().to_string()));
    s
}

#[cfg(test)]
mod tests {
    use super::{WIDTH, wrap};

    #[test]
    fn wrapped_lines_fit_and_keep_every_word() {
        let text = "one two three ".repeat(40);
        let w = wrap("  [PASS]", "         ", &text);
        assert!(w.lines().all(|l| l.chars().count() <= WIDTH), "{w}");
        assert!(w.lines().skip(1).all(|l| l.starts_with("         ") && !l.starts_with("          ")));
        let words: Vec<&str> = w.split_whitespace().collect();
        assert_eq!(words.len(), 1 + 120);
    }
}
