//! What the figures show of a closed loop beside θ and θ̇, on its grid: the
//! control U, the crank torque τ_u it stands for, and the model's outputs
//! (for the slider crank the piston's position and velocity).

use lagrangen_runtime::{Kind, Mechanism};

use crate::sim::{Run, UMode};

/// One output of the model along a run.
#[derive(Debug, Clone)]
pub struct OutputSeries {
    /// The output's name in the model file (`piston_x`, …).
    pub name: String,
    /// Its unit (`m`, `m/s`, …).
    pub unit: String,
    /// Its description in the model file.
    pub description: String,
    /// Its value at each grid time.
    pub values: Vec<f64>,
}

/// The derived signals of one run.
#[derive(Debug, Clone)]
pub struct Signals {
    /// U at each grid time: rad/s² (an angular acceleration, the paper's
    /// convention) or N·m (when U is applied as a raw torque).
    pub u: Vec<f64>,
    /// The crank torque τ_u at each grid time, N·m: M(θ)·U with the model's
    /// mass matrix at the controller's (nominal) parameters, or U itself when
    /// it is applied as a raw torque.
    pub tau_u: Vec<f64>,
    /// The model's outputs.
    pub outputs: Vec<OutputSeries>,
}

/// The signals of `run` on the model `m` at the parameters `p`.
pub fn of<M: Mechanism>(m: &M, p: &M::Params, run: &Run<M::Params>) -> Signals {
    of_samples(m, p, &run.x, run.control(), run.spec.lp.u_mode == UMode::Torque)
}

/// The signals of the states `x` (rad, rad/s) under the controls `u`
/// (rad/s², or N·m when `u_is_torque`).
pub fn of_samples<M: Mechanism>(m: &M, p: &M::Params, x: &[[f64; 2]], u: Vec<f64>, u_is_torque: bool) -> Signals {
    let nq = m.nq();
    let mut mass = vec![0.0; nq * nq];
    let tau_u = x
        .iter()
        .zip(&u)
        .map(|(x, &u)| {
            if u_is_torque {
                return u;
            }
            m.mass_matrix(&x[..nq], p, &mut mass);
            mass[0] * u
        })
        .collect();
    let outputs = (0..m.count(Kind::Output))
        .filter_map(|i| {
            let v = m.variable(Kind::Output, i)?;
            let values = x.iter().map(|x| m.output(i, x, p).unwrap_or(f64::NAN)).collect();
            Some(OutputSeries { name: v.name.to_string(), unit: v.unit.to_string(), description: v.description.to_string(), values })
        })
        .collect();
    Signals { u, tau_u, outputs }
}

#[cfg(test)]
mod tests {
    use lagrangen_generated::slider_crank as sc;
    use lagrangen_runtime::Mechanism;

    /// τ_u is the torque that gives the acceleration U: rhs(x, [τ_u, 0]) −
    /// rhs(x, 0) = [0, U]; the piston's position is l₂cos θ + √(l₃² − l₂²sin²θ)
    /// (the geometry, by hand) and its velocity the derivative (a central
    /// difference along θ).
    #[test]
    fn the_torque_gives_the_acceleration_and_the_piston_follows_the_geometry() {
        let m = sc::Model;
        let p = m.default_params();
        let x: Vec<[f64; 2]> = (0..7).map(|k| [-2.3 + 0.25 * f64::from(k), 1.5 - 0.4 * f64::from(k)]).collect();
        let u: Vec<f64> = (0..7).map(|k| 40.0 - 13.0 * f64::from(k)).collect();
        let s = super::of_samples(&m, &p, &x, u.clone(), false);
        let (l2, l3) = (0.04, 0.2);
        let piston = |th: f64| l2 * th.cos() + (l3 * l3 - l2 * l2 * th.sin().powi(2)).sqrt();
        let px = s.outputs.iter().find(|o| o.name == "piston_x").expect("piston_x");
        let pv = s.outputs.iter().find(|o| o.name == "piston_v").expect("piston_v");
        for k in 0..x.len() {
            let (mut f0, mut f1) = ([0.0; 2], [0.0; 2]);
            m.rhs(&x[k], &[0.0, 0.0], &p, &mut f0);
            m.rhs(&x[k], &[s.tau_u[k], 0.0], &p, &mut f1);
            assert!((f1[1] - f0[1] - u[k]).abs() <= 1e-9 * u[k].abs().max(1.0), "U {} vs {}", u[k], f1[1] - f0[1]);
            let th = x[k][0];
            assert!((px.values[k] - piston(th)).abs() < 1e-12, "piston_x {} vs {}", px.values[k], piston(th));
            let h = 1e-6;
            let v = (piston(th + h) - piston(th - h)) / (2.0 * h) * x[k][1];
            assert!((pv.values[k] - v).abs() < 1e-7, "piston_v {} vs {v}", pv.values[k]);
        }
        // U as a raw torque is its own torque.
        assert_eq!(super::of_samples(&m, &p, &x, u.clone(), true).tau_u, u);
    }
}
