//! `modelDescription.xml` for FMI 3.0 and FMI 2.0, from the mechanism
//! through the same [`Layout`] as the binary: names, units (with their SI
//! base units, and degrees or millimetres as display units), descriptions
//! and start values from the model file, and the model structure with the
//! dependencies of each derivative, read off the sparsity of the generated
//! Jacobians.

use std::fmt::Write;

use lagrangen_runtime::{Kind, Mechanism, Parameters, rng::SplitMix64};

use crate::layout::{Layout, Slot, name};

/// The FMI version of a description.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Version {
    /// FMI 3.0.
    Fmi3,
    /// FMI 2.0.
    Fmi2,
}

/// What the description says about the FMU besides the model.
#[derive(Clone, Debug)]
pub struct Options {
    /// FMI 3.0 or 2.0.
    pub version: Version,
    /// Whether the FMU offers Model Exchange.
    pub model_exchange: bool,
    /// Whether the FMU offers Co-Simulation.
    pub co_simulation: bool,
    /// The model identifier: the binary's file name without extension.
    pub identifier: String,
    /// The instantiation token (FMI 3) or GUID (FMI 2) that the binary checks.
    pub token: String,
    /// The model's description (the model file's `description`).
    pub description: String,
    /// `generationTool`, e.g. `lagrangen 0.1.0`.
    pub tool: String,
    /// The default experiment's stop time, s.
    pub stop_time: f64,
}

/// The text of modelDescription.xml for mechanism `m` with parameter start values `p`.
pub fn model_description<M: Mechanism>(m: &M, p: &M::Params, o: &Options) -> String {
    let l = Layout::of(m);
    let deps = dependencies(m, p, &l);
    let mut s = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let v3 = o.version == Version::Fmi3;
    let (version, token_attr) = if v3 { ("3.0", "instantiationToken") } else { ("2.0", "guid") };
    let _ = writeln!(
        s,
        "<fmiModelDescription fmiVersion=\"{version}\" modelName=\"{}\" {token_attr}=\"{}\" description=\"{}\" generationTool=\"{}\" variableNamingConvention=\"flat\"{}>",
        escape(m.name()),
        escape(&o.token),
        escape(&o.description),
        escape(&o.tool),
        if v3 { "" } else { " numberOfEventIndicators=\"0\"" }
    );
    let id = escape(&o.identifier);
    let (dd, fmu_state, ser) = if v3 { ("providesDirectionalDerivatives", "canGetAndSetFMUState", "canSerializeFMUState") } else { ("providesDirectionalDerivative", "canGetAndSetFMUstate", "canSerializeFMUstate") };
    if o.model_exchange {
        let extra = if v3 { " needsCompletedIntegratorStep=\"false\"" } else { " completedIntegratorStepNotNeeded=\"true\"" };
        let _ = writeln!(s, "  <ModelExchange modelIdentifier=\"{id}\" {dd}=\"true\" {fmu_state}=\"false\" {ser}=\"false\"{extra}/>");
    }
    if o.co_simulation {
        let extra = if v3 { " hasEventMode=\"false\"" } else { "" };
        let _ = writeln!(s, "  <CoSimulation modelIdentifier=\"{id}\" {dd}=\"true\" {fmu_state}=\"false\" {ser}=\"false\" canHandleVariableCommunicationStepSize=\"true\"{extra}/>");
    }
    unit_definitions(&mut s, m, &l);
    let _ = writeln!(s, "  <DefaultExperiment startTime=\"0\" stopTime=\"{}\" tolerance=\"{:e}\"/>", num(o.stop_time), crate::instance::DEFAULT_RTOL);
    s.push_str("  <ModelVariables>\n");
    for slot in l.slots() {
        variable(&mut s, m, p, &l, slot, o.version);
    }
    s.push_str("  </ModelVariables>\n  <ModelStructure>\n");
    structure(&mut s, &l, &deps, o.version);
    s.push_str("  </ModelStructure>\n</fmiModelDescription>\n");
    s
}

/// XML (and HTML) text with `& < > "` escaped and line breaks as spaces.
pub fn escape(t: &str) -> String {
    t.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;").replace('\n', " ")
}

/// A number that reads back to the same f64.
fn num(v: f64) -> String {
    format!("{v:?}")
}

/// The unit of a slot, as the model file writes it (empty for none).
fn unit_of<M: Mechanism>(m: &M, slot: Slot) -> String {
    let u = |k: Kind, i: usize| m.variable(k, i).map(|v| v.unit.to_string()).unwrap_or_default();
    match slot {
        Slot::Time => "s".into(),
        Slot::State(i) => u(Kind::State, i),
        Slot::Derivative(i) => per_second(&u(Kind::State, i)),
        Slot::Input(i) => u(Kind::Input, i),
        Slot::Output(i) => u(Kind::Output, i),
        Slot::Energy => "J".into(),
        Slot::Parameter(i) => u(Kind::Parameter, i),
    }
}

/// `unit/s`, written as the model files write rates (`rad/s`, `m/s^2`).
fn per_second(unit: &str) -> String {
    match unit {
        "" | "1" => "1/s".into(),
        u if u.ends_with("/s^2") => format!("{}/s^3", &u[..u.len() - 4]),
        u if u.ends_with("/s") => format!("{}^2", u),
        u => format!("{u}/s"),
    }
}

/// The SI base-unit exponents of a unit written as a product of powers
/// (`kg*m^2`, `N*m`, `m/s^2`, `rad/s`); `None` when a factor is not known.
pub fn base_units(unit: &str) -> Option<[(&'static str, i32); 8]> {
    // kg, m, s, A, K, mol, cd, rad
    const NAMES: [&str; 8] = ["kg", "m", "s", "A", "K", "mol", "cd", "rad"];
    let mut e = [0i32; 8];
    if unit.is_empty() || unit == "1" {
        return Some(NAMES.map(|n| (n, 0)));
    }
    let mut sign = 1;
    let mut rest = unit;
    while !rest.is_empty() {
        let end = rest.find(['*', '/']).unwrap_or(rest.len());
        let factor = &rest[..end];
        let (sym, pow) = match factor.split_once('^') {
            Some((s, p)) => (s, p.parse::<i32>().ok()?),
            None => (factor, 1),
        };
        let add: &[(usize, i32)] = match sym {
            "kg" => &[(0, 1)],
            "m" => &[(1, 1)],
            "s" => &[(2, 1)],
            "A" => &[(3, 1)],
            "K" => &[(4, 1)],
            "mol" => &[(5, 1)],
            "cd" => &[(6, 1)],
            "rad" => &[(7, 1)],
            "1" => &[],
            "N" => &[(0, 1), (1, 1), (2, -2)],
            "J" => &[(0, 1), (1, 2), (2, -2)],
            "W" => &[(0, 1), (1, 2), (2, -3)],
            "Pa" => &[(0, 1), (1, -1), (2, -2)],
            "Hz" => &[(2, -1)],
            _ => return None,
        };
        for (i, k) in add {
            e[*i] += sign * pow * k;
        }
        if end == rest.len() {
            break;
        }
        sign = if rest.as_bytes()[end] == b'/' { -1 } else { 1 };
        rest = &rest[end + 1..];
    }
    let mut out = NAMES.map(|n| (n, 0));
    for (o, v) in out.iter_mut().zip(e) {
        o.1 = v;
    }
    Some(out)
}

/// The display unit of a unit: degrees for radians, millimetres for metres (FMI: value_display = factor·value).
fn display_unit(unit: &str) -> Option<(String, f64)> {
    let deg = 180.0 / std::f64::consts::PI;
    if let Some(rest) = unit.strip_prefix("rad") {
        return (rest.is_empty() || rest.starts_with('/')).then(|| (format!("deg{rest}"), deg));
    }
    if let Some(rest) = unit.strip_prefix('m') {
        return (rest.is_empty() || rest.starts_with('/')).then(|| (format!("mm{rest}"), 1000.0));
    }
    None
}

fn unit_definitions<M: Mechanism>(s: &mut String, m: &M, l: &Layout) {
    let mut units: Vec<String> = Vec::new();
    for slot in l.slots() {
        let u = unit_of(m, slot);
        if !u.is_empty() && !units.contains(&u) {
            units.push(u);
        }
    }
    if units.is_empty() {
        return;
    }
    s.push_str("  <UnitDefinitions>\n");
    for u in &units {
        let _ = write!(s, "    <Unit name=\"{}\">", escape(u));
        if let Some(b) = base_units(u) {
            s.push_str("<BaseUnit");
            for (n, e) in b.iter().filter(|(_, e)| *e != 0) {
                let _ = write!(s, " {n}=\"{e}\"");
            }
            s.push_str("/>");
        }
        if let Some((d, f)) = display_unit(u) {
            let _ = write!(s, "<DisplayUnit name=\"{}\" factor=\"{}\"/>", escape(&d), num(f));
        }
        s.push_str("</Unit>\n");
    }
    s.push_str("  </UnitDefinitions>\n");
}

fn description_of<M: Mechanism>(m: &M, slot: Slot) -> String {
    let d = |k: Kind, i: usize| m.variable(k, i).map(|v| v.description.to_string()).unwrap_or_default();
    match slot {
        Slot::Time => "time".into(),
        Slot::State(i) => d(Kind::State, i),
        Slot::Derivative(i) => format!("time derivative of {}", name(m, Slot::State(i))),
        Slot::Input(i) => d(Kind::Input, i),
        Slot::Output(i) => d(Kind::Output, i),
        Slot::Energy => "total energy T + V".into(),
        Slot::Parameter(i) => d(Kind::Parameter, i),
    }
}

fn variable<M: Mechanism>(s: &mut String, m: &M, p: &M::Params, l: &Layout, slot: Slot, v: Version) {
    let vr = l.vr(slot);
    let (causality, variability, initial, start): (&str, &str, Option<&str>, Option<f64>) = match slot {
        Slot::Time => ("independent", "continuous", None, None),
        Slot::State(_) => ("local", "continuous", Some("exact"), Some(0.0)),
        Slot::Derivative(_) => ("local", "continuous", Some("calculated"), None),
        Slot::Input(_) => ("input", "continuous", None, Some(0.0)),
        Slot::Output(_) | Slot::Energy => ("output", "continuous", Some("calculated"), None),
        Slot::Parameter(i) => {
            let n = m.variable(Kind::Parameter, i).map(|v| v.name).unwrap_or_default();
            ("parameter", "tunable", Some("exact"), p.get(n))
        }
    };
    let unit = unit_of(m, slot);
    let mut attrs = String::new();
    if !unit.is_empty() {
        let _ = write!(attrs, " unit=\"{}\"", escape(&unit));
        if let Some((d, _)) = display_unit(&unit) {
            let _ = write!(attrs, " displayUnit=\"{}\"", escape(&d));
        }
    }
    if let Slot::Derivative(i) = slot {
        // FMI 3 names the state's value reference, FMI 2 its 1-based index in ModelVariables.
        let r = match v {
            Version::Fmi3 => l.vr(Slot::State(i)),
            Version::Fmi2 => l.vr(Slot::State(i)) + 1,
        };
        let _ = write!(attrs, " derivative=\"{r}\"");
    }
    if let Some(st) = start {
        let _ = write!(attrs, " start=\"{}\"", num(st));
    }
    let desc = description_of(m, slot);
    let desc = if desc.is_empty() { String::new() } else { format!(" description=\"{}\"", escape(&desc)) };
    let init = initial.map(|i| format!(" initial=\"{i}\"")).unwrap_or_default();
    let nm = escape(&name(m, slot));
    match v {
        Version::Fmi3 => {
            let _ = writeln!(s, "    <Float64 name=\"{nm}\" valueReference=\"{vr}\" causality=\"{causality}\" variability=\"{variability}\"{init}{desc}{attrs}/>");
        }
        Version::Fmi2 => {
            let _ = writeln!(s, "    <ScalarVariable name=\"{nm}\" valueReference=\"{vr}\" causality=\"{causality}\" variability=\"{variability}\"{init}{desc}><Real{attrs}/></ScalarVariable>");
        }
    }
}

/// For each derivative, the states and inputs it depends on: the entries
/// of ∂f/∂x and ∂f/∂u that are not zero at any of 8 pseudo-random states
/// (|qᵢ| ≤ 1, |q̇ᵢ| ≤ 1, |uⱼ| ≤ 1; a NaN counts as a dependency). An entry
/// that is identically zero is zero at every sample; one that is not is
/// zero at all eight only on a set of measure zero.
pub fn dependencies<M: Mechanism>(m: &M, p: &M::Params, l: &Layout) -> Vec<Vec<Slot>> {
    let (nx, nu) = (l.nx, l.nu);
    let mut nz_x = vec![false; nx * nx];
    let mut nz_u = vec![false; nx * nu];
    let mut rng = SplitMix64::new(0xf4_1d);
    let (mut x, mut u) = (vec![0.0; nx], vec![0.0; nu]);
    let (mut f, mut jx, mut ju) = (vec![0.0; nx], vec![0.0; nx * nx], vec![0.0; nx * nu]);
    for _ in 0..8 {
        x.iter_mut().chain(u.iter_mut()).for_each(|v| *v = 2.0 * rng.next_f64() - 1.0);
        m.rhs_and_jacobians(&x, &u, p, &mut f, &mut jx, &mut ju);
        for (n, j) in nz_x.iter_mut().zip(&jx) {
            *n |= *j != 0.0;
        }
        for (n, j) in nz_u.iter_mut().zip(&ju) {
            *n |= *j != 0.0;
        }
    }
    (0..nx)
        .map(|i| {
            let mut d: Vec<Slot> = (0..nx).filter(|&j| nz_x[i * nx + j]).map(Slot::State).collect();
            d.extend((0..nu).filter(|&j| nz_u[i * nu + j]).map(Slot::Input));
            d
        })
        .collect()
}

fn structure(s: &mut String, l: &Layout, deps: &[Vec<Slot>], v: Version) {
    // FMI 2 refers to variables by 1-based index; with every value reference
    // listed in order, index = value reference + 1.
    let r = |slot: Slot| match v {
        Version::Fmi3 => l.vr(slot),
        Version::Fmi2 => l.vr(slot) + 1,
    };
    let list = |d: &[Slot]| d.iter().map(|x| r(*x).to_string()).collect::<Vec<_>>().join(" ");
    let outputs: Vec<Slot> = (0..l.ny).map(Slot::Output).chain([Slot::Energy]).collect();
    let states: Vec<Slot> = (0..l.nx).map(Slot::State).collect();
    // Outputs are functions of the state alone (the model's outputs take x).
    let derivs: Vec<(Slot, &Vec<Slot>)> = (0..l.nx).map(|i| (Slot::Derivative(i), &deps[i])).collect();
    match v {
        Version::Fmi3 => {
            for o in &outputs {
                let _ = writeln!(s, "    <Output valueReference=\"{}\" dependencies=\"{}\"/>", r(*o), list(&states));
            }
            for (d, dep) in &derivs {
                let _ = writeln!(s, "    <ContinuousStateDerivative valueReference=\"{}\" dependencies=\"{}\"/>", r(*d), list(dep));
            }
            for (d, _) in &derivs {
                let _ = writeln!(s, "    <InitialUnknown valueReference=\"{}\"/>", r(*d));
            }
            for o in &outputs {
                let _ = writeln!(s, "    <InitialUnknown valueReference=\"{}\"/>", r(*o));
            }
        }
        Version::Fmi2 => {
            s.push_str("    <Outputs>\n");
            for o in &outputs {
                let _ = writeln!(s, "      <Unknown index=\"{}\" dependencies=\"{}\"/>", r(*o), list(&states));
            }
            s.push_str("    </Outputs>\n    <Derivatives>\n");
            for (d, dep) in &derivs {
                let _ = writeln!(s, "      <Unknown index=\"{}\" dependencies=\"{}\"/>", r(*d), list(dep));
            }
            s.push_str("    </Derivatives>\n    <InitialUnknowns>\n");
            // Sorted by index: derivatives come before the outputs.
            for x in derivs.iter().map(|(d, _)| *d).chain(outputs.iter().copied()) {
                let _ = writeln!(s, "      <Unknown index=\"{}\"/>", r(x));
            }
            s.push_str("    </InitialUnknowns>\n");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base_units_of_the_units_that_model_files_use() {
        let e = |u: &str| base_units(u).map(|b| b.iter().filter(|(_, e)| *e != 0).map(|(n, e)| format!("{n}{e}")).collect::<Vec<_>>().join(" "));
        assert_eq!(e("N*m").as_deref(), Some("kg1 m2 s-2"));
        assert_eq!(e("m/s^2").as_deref(), Some("m1 s-2"));
        assert_eq!(e("rad/s").as_deref(), Some("s-1 rad1"));
        assert_eq!(e("kg*m^2").as_deref(), Some("kg1 m2"));
        assert_eq!(e("N*m*s/rad").as_deref(), Some("kg1 m2 s-1 rad-1"));
        assert_eq!(e("1").as_deref(), Some(""));
        assert_eq!(e("furlong"), None);
    }

    #[test]
    fn rates_of_units() {
        assert_eq!(per_second("rad"), "rad/s");
        assert_eq!(per_second("rad/s"), "rad/s^2");
        assert_eq!(per_second("m/s"), "m/s^2");
        assert_eq!(per_second("1"), "1/s");
    }

    #[test]
    fn display_units_only_for_radians_and_metres() {
        assert_eq!(display_unit("rad/s").map(|d| d.0), Some("deg/s".into()));
        assert_eq!(display_unit("m").map(|d| d.1), Some(1000.0));
        assert_eq!(display_unit("mol"), None);
        assert_eq!(display_unit("rad*m"), None);
    }
}
