//! The value references of an FMU: one numbering of a mechanism's
//! variables, shared by the C ABI and by `modelDescription.xml`, so that
//! the two cannot disagree.
//!
//! | value references | variables | FMI name |
//! |---|---|---|
//! | 0 | the time, s | `lagrangen.time` |
//! | 1 ..= nx | the states x = [q, q̇] | the state's name (`theta`, `theta_dot`) |
//! | nx+1 ..= 2nx | their derivatives ẋ | `der(theta)`, `der(theta_dot)` |
//! | then nu | the inputs u | the input's name |
//! | then ny | the named outputs | the output's name |
//! | then 1 | the total energy E = T + V, J | `lagrangen.energy` |
//! | then np | the parameters | the parameter's name |
//!
//! The model file's names are plain identifiers (`[a-z][a-z0-9_]*`, none
//! ending in `_dot`), so `der(…)`, `lagrangen.time` and `lagrangen.energy`
//! cannot be one of them: no user name can collide with a name of ours. (A
//! model may well name a coordinate or an output `time`, which is why the
//! independent variable is not called that.)

use lagrangen_runtime::{Kind, Mechanism};

/// The name of the energy output, which no model file's identifier can be.
pub const ENERGY: &str = "lagrangen.energy";

/// The name of the independent variable (s), which no model file's identifier can be.
pub const TIME: &str = "lagrangen.time";

/// What a value reference refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slot {
    /// The independent variable, s.
    Time,
    /// State `i` of x = [q, q̇].
    State(usize),
    /// The derivative of state `i`.
    Derivative(usize),
    /// Input `i`.
    Input(usize),
    /// Named output `i`.
    Output(usize),
    /// The total energy, J.
    Energy,
    /// Parameter `i`.
    Parameter(usize),
}

/// The sizes of a mechanism, and through them its value references.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Layout {
    /// Number of states, 2·nq.
    pub nx: usize,
    /// Number of inputs.
    pub nu: usize,
    /// Number of named outputs.
    pub ny: usize,
    /// Number of parameters.
    pub np: usize,
}

impl Layout {
    /// The layout of a mechanism.
    pub fn of<M: Mechanism>(m: &M) -> Layout {
        Layout { nx: m.nx(), nu: m.nu(), ny: m.count(Kind::Output), np: m.count(Kind::Parameter) }
    }

    /// The number of value references (0 ..= `len() − 1`).
    pub fn len(&self) -> usize {
        2 + 2 * self.nx + self.nu + self.ny + self.np
    }

    /// Never empty: there is always the time and the energy.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// What value reference `vr` refers to; `None` past the end.
    pub fn slot(&self, vr: u32) -> Option<Slot> {
        let mut i = vr as usize;
        if i == 0 {
            return Some(Slot::Time);
        }
        i -= 1;
        for (n, f) in [
            (self.nx, Slot::State as fn(usize) -> Slot),
            (self.nx, Slot::Derivative),
            (self.nu, Slot::Input),
            (self.ny, Slot::Output),
        ] {
            if i < n {
                return Some(f(i));
            }
            i -= n;
        }
        if i == 0 {
            return Some(Slot::Energy);
        }
        i -= 1;
        (i < self.np).then_some(Slot::Parameter(i))
    }

    /// The value reference of a slot.
    pub fn vr(&self, slot: Slot) -> u32 {
        let i = match slot {
            Slot::Time => 0,
            Slot::State(i) => 1 + i,
            Slot::Derivative(i) => 1 + self.nx + i,
            Slot::Input(i) => 1 + 2 * self.nx + i,
            Slot::Output(i) => 1 + 2 * self.nx + self.nu + i,
            Slot::Energy => 1 + 2 * self.nx + self.nu + self.ny,
            Slot::Parameter(i) => 2 + 2 * self.nx + self.nu + self.ny + i,
        };
        i as u32
    }

    /// Every slot, in the order of the value references.
    pub fn slots(&self) -> impl Iterator<Item = Slot> + '_ {
        (0..self.len() as u32).filter_map(|vr| self.slot(vr))
    }
}

/// The FMI name of a slot of `m`.
pub fn name<M: Mechanism>(m: &M, slot: Slot) -> String {
    let var = |k: Kind, i: usize| m.variable(k, i).map(|v| v.name.to_string()).unwrap_or_default();
    match slot {
        Slot::Time => TIME.into(),
        Slot::State(i) => var(Kind::State, i),
        Slot::Derivative(i) => format!("der({})", var(Kind::State, i)),
        Slot::Input(i) => var(Kind::Input, i),
        Slot::Output(i) => var(Kind::Output, i),
        Slot::Energy => ENERGY.into(),
        Slot::Parameter(i) => var(Kind::Parameter, i),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_value_reference_is_one_slot_and_back() {
        let l = Layout { nx: 4, nu: 2, ny: 3, np: 5 };
        let slots: Vec<Slot> = l.slots().collect();
        assert_eq!(slots.len(), l.len());
        assert_eq!(l.len(), 2 + 8 + 2 + 3 + 5);
        for (vr, s) in slots.iter().enumerate() {
            assert_eq!(l.vr(*s), vr as u32, "{s:?}");
        }
        assert_eq!(slots[0], Slot::Time);
        assert_eq!(slots[1], Slot::State(0));
        assert_eq!(slots[5], Slot::Derivative(0));
        assert_eq!(slots[9], Slot::Input(0));
        assert_eq!(slots[11], Slot::Output(0));
        assert_eq!(slots[14], Slot::Energy);
        assert_eq!(slots[15], Slot::Parameter(0));
        assert_eq!(l.slot(l.len() as u32), None);
        assert_eq!(l.slot(u32::MAX), None);
    }
}
