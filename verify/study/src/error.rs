//! Why a study could not run or be written.

use std::path::PathBuf;

/// Why a simulation, an LQR design or a closed loop could not run, or its
/// files could not be written.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// The initial state does not have one entry per state.
    #[error("the initial state has {got} entries, the model has {want} states")]
    InitialState {
        /// Entries given.
        got: usize,
        /// The model's states.
        want: usize,
    },
    /// Not one input signal per input.
    #[error("{got} input signals for a model with {want} inputs")]
    Inputs {
        /// Signals given.
        got: usize,
        /// The model's inputs.
        want: usize,
    },
    /// The end time is not positive and finite.
    #[error("the end time must be positive and finite, not {0}")]
    EndTime(f64),
    /// The integration stopped (the error says where, with the state).
    #[error(transparent)]
    Integration(#[from] lagrangen_numerics::ode::OdeError),
    /// The model has no equilibrium of that name.
    #[error("`{name}` is not an equilibrium of `{model}`; its equilibria are {known}")]
    UnknownEquilibrium {
        /// The name asked for.
        name: String,
        /// The model.
        model: String,
        /// The model's equilibria, comma-separated (`none`).
        known: String,
    },
    /// The Riccati equation has no stabilizing solution there.
    #[error("no stabilizing LQR at `{at}`: {source} (controllability rank {rank} of {states})")]
    NoLqr {
        /// The equilibrium.
        at: String,
        /// What the solver found.
        source: lagrangen_numerics::riccati::RiccatiError,
        /// The rank of the controllability matrix.
        rank: usize,
        /// The number of states.
        states: usize,
    },
    /// A figure could not be drawn.
    #[error(transparent)]
    Figure(#[from] lagrangen_plot::PlotError),
    /// A report template failed to render (a bug of lagrangen).
    #[error("{file}: {message}")]
    Template {
        /// `report.md` or `report.html`.
        file: &'static str,
        /// What askama said.
        message: String,
    },
    /// A file could not be written.
    #[error("{}: cannot write: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// What the system said.
        source: std::io::Error,
    },
}
