//! Throwaway: writes the audit's reports (text, markdown, JSON, report
//! findings) of the paper and of mutated copies of it into
//! `$AUDIT_SNAPSHOT_DIR`, to diff before and after a refactoring.

use std::path::{Path, PathBuf};

use lagrangen_audit as audit;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn write(dir: &Path, name: &str, a: &audit::Audit) {
    let d = dir.join(name);
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("text.txt"), a.text()).unwrap();
    a.write(&d).unwrap();
    let rf: String = a.report_findings().iter().map(|f| format!("{}\n{}\n{}\n\n", f.severity, f.title, f.detail)).collect();
    std::fs::write(d.join("report.txt"), rf).unwrap();
}

#[test]
#[ignore]
fn snapshot() {
    let dir = PathBuf::from(std::env::var("AUDIT_SNAPSHOT_DIR").unwrap_or_else(|_| "/tmp/h2-audit-snapshot".into()));
    let paper = std::fs::read_to_string(root().join(audit::DEFAULT_PAPER)).unwrap();
    let extra_group = "[[equation.group]]\nname = \"damping\"\nterms = [\"b2*theta2_dot\"]\n[[equation.group]]\nname = \"extra\"\nfactor = \"m2*theta2_dot^2\"\nterms = [\"l2^3*cos(theta2)\"]\n";
    let mutations: &[(&str, &[(&str, &str)])] = &[
        ("paper", &[]),
        ("eq9_dropped_term", &[("  \"l2^2\",\n", "")]),
        ("eq9_extra_term", &[("terms = [\"b2*theta2_dot\"]", "terms = [\"b2*theta2_dot\", \"b2*theta2_dot*l2\"]")]),
        ("eq9_group_factor", &[("factor = \"m4*theta2_dot^2\"", "factor = \"m4*theta2_dot\"")]),
        ("eq9_dropped_group", &[("[[equation.group]]\nname = \"damping\"\nterms = [\"b2*theta2_dot\"]\n", "")]),
        ("eq9_extra_group", &[("[[equation.group]]\nname = \"damping\"\nterms = [\"b2*theta2_dot\"]\n", extra_group)]),
        ("eq9_swapped_factor", &[("factor = \"-m3\"", "factor = \"-m4\"")]),
        ("eq6_velocity_fixed", &[("factor = \"m3*theta2_ddot^2\"", "factor = \"m3*theta2_dot^2\"")]),
        ("table_value", &[("{ symbol = \"m3\", value = \"0,5\"", "{ symbol = \"m3\", value = \"0,6\"")]),
        ("eq17_digit", &[("[\"-40.8333\", \"-0.4167\"]", "[\"-40.8383\", \"-0.4167\"]")]),
        ("eq2_scaled", &[("factor = \"l2\"", "factor = \"2*l2\"")]),
        ("eq22_p", &[("[\"3.121\", \"3.1628\"]", "[\"3.121\", \"3.1682\"]")]),
        ("eq23_gains", &[("\"3162.8480\"", "\"3162.9\"")]),
        ("eq18_offset", &[("-40.8333*x1 - 0.4167*x2 + U", "-40.8333*(x1 + pi/2) - 0.4167*x2 + U")]),
        ("eq12_gravity", &[("factor = \"m3\"\nterms = [\"(g*l2*cos(x1)/2)\"]", "factor = \"-m3/M\"\nterms = [\"(g*l2*cos(x1)/2)\"]")]),
    ];
    for (name, edits) in mutations {
        let mut text = paper.clone();
        for (from, to) in *edits {
            assert!(text.contains(from), "{name}: `{from}` not found");
            text = text.replacen(from, to, 1);
        }
        eprintln!("snapshot {name}");
        match audit::audit_str(&text, &root()) {
            Ok(a) => write(&dir, name, &a),
            Err(e) => {
                std::fs::create_dir_all(dir.join(name)).unwrap();
                std::fs::write(dir.join(name).join("error.txt"), e.to_string()).unwrap();
            }
        }
    }
}
