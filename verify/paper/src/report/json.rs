//! `results.json`.

use serde_json::{Value, json};

use crate::control;
use crate::sweep::{self, OneAtATime, Sweep};
use crate::{Results, Variant};

fn one_at_a_time<P>(rows: &[OneAtATime<P>]) -> Vec<serde_json::Value> {
    rows.iter()
        .map(|o| {
            json!({
                "parameter": o.parameter, "nominal": o.nominal, "changes": sweep::CHANGES,
                "steady_mean_e1_rad": o.results.iter().map(|c| c.metrics.steady_mean_e1).collect::<Vec<_>>(),
                "steady_amplitude_e1_rad": o.results.iter().map(|c| c.metrics.steady_amp_e1).collect::<Vec<_>>(),
                "steady_peak_abs_e1_rad": o.results.iter().map(|c| c.metrics.steady_peak_e1).collect::<Vec<_>>(),
            })
        })
        .collect()
}

/// `results.json`: every number of the study, SI units in the key names.
pub fn results_json<P: Clone>(r: &Results<P>) -> serde_json::Value {
    let d = &r.design;
    let m = |v: &Variant<P>| {
        json!({
            "key": v.key, "label": v.label,
            "max_abs_e1_0_10_rad": v.metrics.max_e1_0_10, "max_abs_e1_5_10_rad": v.metrics.max_e1_5_10,
            "steady_mean_e1_rad": v.metrics.steady_mean_e1, "steady_amplitude_e1_rad": v.metrics.steady_amp_e1,
            "steady_peak_abs_e1_rad": v.metrics.steady_peak_e1,
            "steady_mean_e2_rad_per_s": v.metrics.steady_mean_e2, "steady_amplitude_e2_rad_per_s": v.metrics.steady_amp_e2,
            "steady_window_s": [v.metrics.steady_from, v.metrics.steady_to],
            "exact_steady_state_deviation_rad": v.exact_deviation,
        })
    };
    json!({
        "model": r.geometry.model,
        "geometry": {
            "table1": r.geometry.table1,
            "parameters": r.geometry.params.iter().map(|g| json!({"name": g.name, "value": g.value, "unit": g.unit, "table1": g.table1})).collect::<Vec<_>>(),
        },
        "paper_vs_this_geometry": r.comparisons.iter().map(|c| json!({"name": c.name, "paper": c.paper, "computed": c.computed})).collect::<Vec<_>>(),
        "a": d.a, "b_paper": [0.0, 1.0], "b_torque": d.b_torque, "b_force": d.b_force,
        "q": control::printed::Q, "r": control::printed::R,
        "controllability_rank": d.controllability_rank,
        "p": d.p, "k": d.k,
        "riccati_relative_residual": d.lqr.relative_residual,
        "printed_p_relative_residual": d.printed_p_residual,
        "corrected_p_relative_residual": d.corrected_p_residual,
        "closed_loop_poles": d.lqr.closed_loop_poles.iter().map(|c| [c.re, c.im]).collect::<Vec<_>>(),
        "torque_closed_loop_poles": d.torque_poles.iter().map(|c| [c.re, c.im]).collect::<Vec<_>>(),
        "p_on_printed_a": r.design_printed_a.p, "k_on_printed_a": r.design_printed_a.k,
        "printed_digits_vs_printed_a": r.digits_printed_a.iter().map(|x| json!({"name": x.name, "printed": x.printed, "computed": x.computed, "rounded": x.rounded, "verdict": format!("{:?}", x.verdict), "marked": x.marked()})).collect::<Vec<_>>(),
        "printed_digits": r.digits.iter().map(|x| json!({"name": x.name, "printed": x.printed, "computed": x.computed, "rounded": x.rounded, "verdict": format!("{:?}", x.verdict), "marked": x.marked()})).collect::<Vec<_>>(),
        "fig4": r.fig4.iter().filter(|x| x.sign > 0.0).map(fig4).collect::<Vec<_>>(),
        "fig4_reversed": r.fig4.iter().filter(|x| x.sign < 0.0).map(fig4).collect::<Vec<_>>(),
        "closed_loops": r.variants.iter().map(m).collect::<Vec<_>>(),
        "stiffness": r.stiff.iter().map(|s| json!({"convention": s.convention, "method": s.method, "accepted_steps": s.run.stats.accepted_steps, "rejected_steps": s.run.stats.rejected_steps, "rhs_evals": s.run.stats.rhs_evals, "jacobian_evals": s.run.stats.jacobian_evals, "lu_decompositions": s.run.stats.lu_decompositions, "wall_s": s.run.wall.as_secs_f64(), "max_abs_dtheta_vs_radau_rad": s.max_dtheta})).collect::<Vec<_>>(),
        "sweep": {
            "runs": r.sweep.runs,
            "one_at_a_time": one_at_a_time(&r.sweep.one_at_a_time),
            "grid_l2_m": r.sweep.grid_l2, "grid_m3_kg": r.sweep.grid_m3,
            "grid_steady_amplitude_e1_rad": r.sweep.grid.iter().map(|row| row.iter().map(|c| c.metrics.steady_amp_e1).collect::<Vec<_>>()).collect::<Vec<_>>(),
            "torque_conversion": "tau_u = M_nominal(theta)*U",
            "ranking": Sweep::ranking(&r.sweep.one_at_a_time),
        },
        "sweep_true_mass": {
            "torque_conversion": "tau_u = M_true(theta)*U",
            "one_at_a_time": one_at_a_time(&r.sweep.one_at_a_time_true_mass),
            "ranking": Sweep::ranking(&r.sweep.one_at_a_time_true_mass),
        },
        "controllers": r.controllers.entries.iter().map(|e| {
            let o = |x: &crate::controllers::Outcome| json!({"steady_peak_e1": x.steady_peak_e1, "steady_rms_e1": x.steady_rms_e1, "peak_torque": x.steady_peak_torque, "rms_torque": x.steady_rms_torque, "peak_torque_whole_run": x.peak_torque});
            let mut v = o(&e.nominal);
            v["name"] = json!(e.law.name());
            v["with_gas"] = o(&e.with_gas);
            v["monte_carlo_better_fraction"] = if e.monte_carlo_better_fraction.is_finite() { json!(e.monte_carlo_better_fraction) } else { serde_json::Value::Null };
            v["monte_carlo_plants"] = json!(r.controllers.plants);
            v["units"] = json!({"e1": "rad", "torque": "N*m", "window": "the last 3 reference periods (3*pi s) of 30 s"});
            v
        }).collect::<Vec<_>>(),
        "controllers_targets": r.controllers.targets().iter().map(|(what, met, detail)| json!({"target": what, "met": met, "measured": detail})).collect::<Vec<_>>(),
        "checks": r.checks.iter().map(|c| json!({"name": c.name, "passed": c.passed, "detail": c.detail})).collect::<Vec<_>>(),
        "all_passed": r.checks.iter().all(|c| c.passed),
        "timings_s": r.timings.iter().map(|(n, d)| json!([n, d.as_secs_f64()])).collect::<Vec<_>>(),
    })
}

/// One Fig. 4 run: its reading and direction of F_g, the mechanism at P
/// (torque of F_g's peak, N·m; gravity's stiffness, N·m/rad), its θ range.
fn fig4<P: Clone>(x: &crate::Fig4<P>) -> Value {
    json!({"gas": format!("{:?}", x.gas), "direction": if x.sign < 0.0 { "away from the crank" } else { "towards the crank" }, "torque_at_p_n_m": x.torque, "stiffness_at_p_n_m_per_rad": x.stiffness, "theta_min_rad": x.theta_min, "theta_max_rad": x.theta_max, "switching_times_hit": x.run.hits_every_switch(), "switching_times": x.run.switching_times})
}
