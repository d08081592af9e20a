//! The lowered equations of a mechanism: one DAG and its named roots.

use crate::dag::{Id, Node, reachable};

/// The DAG of a derivation and its roots, for evaluators that run the
/// equations without compiling them. The equations are M(q)·q̈ = r(q, q̇, u)
/// with r = Q − h. Units are those of the model file (SI). `Var` nodes
/// name the model's coordinates, velocities (`<q>_dot`), inputs and
/// parameters; definitions are inlined and `pi` is a constant.
#[derive(Clone, Debug, PartialEq)]
pub struct Program {
    /// The nodes, in topological order.
    pub nodes: Vec<Node>,
    /// `M[i][j]` (symmetric; both triangles point to the same nodes).
    pub mass_matrix: Vec<Vec<Id>>,
    /// `r[i]` = Q_i − h_i, so that M·q̈ = r.
    pub r: Vec<Id>,
    /// ∂M_ij/∂q_k, as `[k][i][j]`.
    pub dmass_dq: Vec<Vec<Vec<Id>>>,
    /// ∂r_i/∂q_k, as `[i][k]`.
    pub dr_dq: Vec<Vec<Id>>,
    /// ∂r_i/∂q̇_k, as `[i][k]`.
    pub dr_dqd: Vec<Vec<Id>>,
    /// ∂Q_i/∂u_j (the input matrix B_q), as `[i][j]`.
    pub input_matrix: Vec<Vec<Id>>,
    /// The total energy T + V, J.
    pub energy: Id,
    /// The model's outputs, in declaration order.
    pub outputs: Vec<Id>,
    /// The drawing's points at q, m: `[x0, y0, x1, y1, …]` over its shapes
    /// in turn (functions of the coordinates and parameters).
    pub drawing: Vec<Id>,
    /// Each equilibrium's coordinates (functions of the parameters).
    pub equilibria: Vec<Vec<Id>>,
    /// Each requirement's expression (`> 0` when it holds).
    pub requirements: Vec<Id>,
    /// The holonomic constraints φ(q) of a closed chain (empty for an open
    /// one); the constrained accelerations solve
    /// [M Jᵀ; J 0]·[q̈; λ] = [r; −J̇·q̇].
    pub constraints: Vec<Id>,
    /// J = ∂φ/∂q, as `[constraint][k]`.
    pub constraint_jacobian: Vec<Vec<Id>>,
    /// J̇·q̇, per constraint.
    pub constraint_bias: Vec<Id>,
}

impl Program {
    /// The nodes that `roots` depend on (themselves included), in
    /// topological order.
    pub fn plan(&self, roots: &[Id]) -> Vec<Id> {
        let need = reachable(&self.nodes, roots);
        (0..self.nodes.len()).filter(|&i| need[i]).collect()
    }
}
