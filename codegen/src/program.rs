//! The lowered equations as data, for evaluators that run them without
//! compiling: the same hash-consed DAG that [`crate::dag::emit`] turns into
//! Rust, with its roots named.
//!
//! Node ids are topological (a node's children have smaller ids), so one
//! pass in id order evaluates everything; [`Program::plan`] lists the nodes
//! that a set of roots needs. `Var` nodes name the model's coordinates,
//! velocities (`<q>_dot`), inputs and parameters; definitions are inlined
//! and `pi` is a constant.

use lagrangen_derive::Derivation;

use crate::dag::{Dag, Id, Node};

/// The DAG of a derivation and its roots. Units are those of the model
/// file (SI).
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
    /// Each equilibrium's coordinates (functions of the parameters).
    pub equilibria: Vec<Vec<Id>>,
    /// Each requirement's expression (`> 0` when it holds).
    pub requirements: Vec<Id>,
}

/// Lowers every quantity of `d` that an evaluator needs into one DAG.
pub fn program(d: &Derivation) -> Program {
    let mut dag = Dag::new(&d.definitions, &crate::body::param_names(d));
    let roots = crate::dynamics::lower_roots(d, &mut dag);
    let energy = dag.lower(&d.energy);
    let outputs = d.outputs.iter().map(|o| dag.lower(&o.expr)).collect();
    let equilibria = d.model.equilibria.iter().map(|e| e.q.iter().map(|q| dag.lower(&q.expr)).collect()).collect();
    let requirements = d.model.requirements.iter().map(|r| dag.lower(&r.src.expr)).collect();
    Program {
        nodes: dag.nodes,
        mass_matrix: roots.m,
        r: roots.r,
        dmass_dq: roots.dm,
        dr_dq: roots.dr_dq,
        dr_dqd: roots.dr_dqd,
        input_matrix: roots.bq,
        energy,
        outputs,
        equilibria,
        requirements,
    }
}

impl Program {
    /// The nodes that `roots` depend on (themselves included), in
    /// topological order.
    pub fn plan(&self, roots: &[Id]) -> Vec<Id> {
        let need = crate::dag::reachable(&self.nodes, roots);
        (0..self.nodes.len()).filter(|&i| need[i]).collect()
    }

}
