//! `lagrangen simulate` and `gen` on a closed chain (models/closed/). In a
//! test binary of its own, which never derives in-process: a process that
//! holds symbolica's per-user queue (derive/src/queue.rs) keeps it until it
//! exits, so a child `lagrangen` it waits for would wait for it.

use std::path::Path;

/// `lagrangen simulate` on a closed chain: the dependent coordinates and
/// velocities solved from the independent ones of `--x0`, each sample on
/// the constraints, the largest residual reported; `gen` refuses it.
#[test]
fn simulate_solves_the_dependent_coordinates_and_reports_the_residual() {
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("closed_chains").join("four_bar");
    let _ = std::fs::remove_dir_all(&out);
    let run = |args: &[&str]| std::process::Command::new(env!("CARGO_BIN_EXE_lagrangen")).args(args).current_dir(env!("CARGO_MANIFEST_DIR")).output().unwrap();
    let o = run(&["simulate", "models/closed/four_bar.toml", "--x0", "theta2=0.3", "--x0", "theta2_dot=2", "--input", "tau_m=1", "--t-end", "2", "--samples", "101", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let line = stdout.lines().find(|l| l.contains("largest constraint residual")).unwrap_or_else(|| panic!("no residual in {stdout}"));
    let worst: f64 = line.split("samples ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    assert!(worst <= 1e-10, "{line}");
    assert!(stdout.contains("closed chain: 2 constraints, 1 degrees of freedom"), "{stdout}");
    assert!(stdout.lines().all(|l| l.chars().count() <= 100), "stdout lines within 100 columns: {stdout}");
    let text = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let (a, b, c, d) = (0.1f64, 0.35f64, 0.25f64, 0.3f64);
    let mut rows = 0;
    for l in text.lines().skip(1) {
        let v: Vec<f64> = l.split(',').map(|c| c.parse().unwrap()).collect();
        let (t2, t3, t4) = (v[1], v[2], v[3]);
        // The loop closes, by hand.
        let (ex, ey) = (a * t2.cos() + b * t3.cos() - c * t4.cos() - d, a * t2.sin() + b * t3.sin() - c * t4.sin());
        assert!(ex.abs() < 1e-10 && ey.abs() < 1e-10, "the loop is open by ({ex}, {ey}) at {l}");
        // And its velocities: d/dt of the closure.
        let (w2, w3, w4) = (v[4], v[5], v[6]);
        let vx = -a * t2.sin() * w2 - b * t3.sin() * w3 + c * t4.sin() * w4;
        let vy = a * t2.cos() * w2 + b * t3.cos() * w3 - c * t4.cos() * w4;
        assert!(vx.abs() < 1e-9 && vy.abs() < 1e-9, "the loop's velocity is ({vx}, {vy}) at {l}");
        rows += 1;
    }
    assert_eq!(rows, 101);
    let _ = std::fs::remove_dir_all(&out);
    let o = run(&["gen", "models/closed/four_bar.toml", "--out", out.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    let _ = std::fs::remove_dir_all(&out);
    assert!(err.contains("four_bar.toml: key `constraint[0].expr`: code generation for models with [[constraint]]s (closed chains) is not supported yet"), "{err}");
}
