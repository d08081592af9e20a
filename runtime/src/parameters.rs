//! A model's parameter values and why values are refused.

use core::fmt;

use crate::domain::DomainProblem;

/// Why a set of parameter values was refused by `Params::set` or
/// `Params::validate`. `NQ` is the model's number of coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ParamError<const NQ: usize> {
    /// A name that is not a parameter of the model; `valid` lists those that are.
    Unknown {
        /// The model's parameters.
        valid: &'static [&'static str],
    },
    /// A value that is NaN or infinite.
    NotFinite {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A `[[requirement]]` of the model file does not hold: `expr > 0` is false.
    Requirement {
        /// The requirement's expression, as written in the model file.
        expr: &'static str,
        /// Its value at the parameters.
        value: f64,
        /// The model file's message.
        message: &'static str,
    },
    /// Somewhere in the coordinates' ranges (the ones declared in the model
    /// file; a full turn for angles), the equations leave their domain:
    /// the geometry is impossible for these values.
    Domain {
        /// What failed.
        problem: DomainProblem,
        /// The names of the coordinates (the order of `q`).
        coordinates: &'static [&'static str],
        /// The sampled configuration where it failed, in SI units.
        q: [f64; NQ],
    },
}

impl<const NQ: usize> fmt::Display for ParamError<NQ> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamError::Unknown { valid } => {
                f.write_str("no parameter of that name; the parameters are ")?;
                for (i, v) in valid.iter().enumerate() {
                    if i > 0 {
                        f.write_str(", ")?;
                    }
                    f.write_str(v)?;
                }
                Ok(())
            }
            ParamError::NotFinite { name, value } => write!(f, "parameter `{name}` is {value}, not a finite number"),
            ParamError::Requirement { expr, value, message } => {
                write!(f, "{message} (the requirement `{expr} > 0` gives {value})")
            }
            ParamError::Domain { problem, coordinates, q } => {
                write!(f, "{problem} at ")?;
                for (i, (c, v)) in coordinates.iter().zip(q.iter()).enumerate() {
                    if i > 0 {
                        f.write_str(", ")?;
                    }
                    write!(f, "{c} = {v}")?;
                }
                f.write_str(match problem {
                    DomainProblem::MassMatrix => ": a mass or inertia is not positive, or the geometry is impossible, for these parameter values",
                    DomainProblem::Equations => ": the geometry is impossible for these parameter values",
                })
            }
        }
    }
}

/// The parameters of a model: a value type with by-name access and a check.
pub trait Parameters: Clone + fmt::Debug {
    /// Why values are refused.
    type Error: fmt::Display + fmt::Debug;
    /// The value of parameter `name`, in its SI unit; `None` when the model
    /// has no such parameter.
    fn get(&self, name: &str) -> Option<f64>;
    /// Sets parameter `name` to `value` (SI units). Refuses an unknown name
    /// and a value that is not finite; it does not check the values
    /// together (that is [`Parameters::validate`]).
    fn set(&mut self, name: &str, value: f64) -> Result<(), Self::Error>;
    /// Checks the values together: each finite, the model file's
    /// requirements, and the real domain of the equations over the
    /// coordinates' ranges (a positive definite, finite mass matrix and a
    /// finite right-hand side at every sample). Call it after changing
    /// parameters; the dynamics functions themselves never check (outside
    /// the domain they return NaN).
    fn validate(&self) -> Result<(), Self::Error>;
}


#[cfg(feature = "std")]
impl<const NQ: usize> std::error::Error for ParamError<NQ> {}
