//! The paper job's failure path: a simulation that leaves the model's domain
//! stops the job with an error naming the run, the time and the state, and
//! keeps what was written (the partial trajectory). The successful run is
//! tested end to end in the workspace's tests/paper.rs.

use lagrangen_generated::slider_crank::Params;
use lagrangen_paper::{self as paper, Options};

#[test]
fn leaving_the_domain_stops_with_time_and_state_and_keeps_the_files() {
    let out = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("paper-domain-error");
    let _ = std::fs::remove_dir_all(&out);
    // A crank longer than the rod: at θ = −π/2, β = l3² − l2² < 0, so the
    // square root of the model is NaN from the first evaluation of Fig. 4.
    let opts = Options { out: out.clone(), progress: false, sweep_grid: 2, params: Params { l2: 0.3, l3: 0.2, ..Params::default() }, ..Options::default() };
    let e = paper::run(&lagrangen_generated::slider_crank::Model, &opts).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("`fig4 piston force`"), "{msg}");
    assert!(msg.contains("non-finite") && msg.contains("t = 0e0") && msg.contains("x = [-1.57"), "{msg}");
    let partial = out.join("fig4_piston_force.partial.csv");
    assert!(msg.contains("fig4_piston_force.partial.csv"), "{msg}");
    assert!(e.files.contains(&partial), "{:?}", e.files);
    let text = std::fs::read_to_string(&partial).unwrap();
    assert!(text.starts_with("t [s],theta [rad],theta_dot [rad/s]\n"), "{text}");
}

#[test]
fn a_run_without_the_derivation_shows_the_audit_errata_in_the_report() {
    let out = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("paper-no-derivation");
    let _ = std::fs::remove_dir_all(&out);
    let consequence = paper::AuditNote { category: String::new(), title: "eq. 23, K[1]: gain <not R⁻¹BᵀP>".into(), detail: "3121 from the printed P".into() };
    let erratum = paper::AuditErratum {
        number: 1,
        severity: "changes a published result".into(),
        changes_result: true,
        location: "eq. 22, [1][1]".into(),
        kind: "P11 misprint <test>".into(),
        printed: "1000.9381".into(),
        corrected: "10003.9381".into(),
        evidence: vec!["numbers: the Riccati solution".into()],
        effect: String::new(),
        consequences: vec![consequence],
    };
    let audit = paper::AuditSummary { verdict: "1 erratum, 1 of which changes a published result; 1 consequence.".into(), errata: 1, changing: 1, consequences: 1, list: vec![erratum], notes: vec![] };
    let opts = Options { out: out.clone(), progress: false, sweep_grid: 2, audit: Some(audit), ..Options::default() };
    let o = paper::run(&lagrangen_generated::slider_crank::Model, &opts).unwrap_or_else(|e| panic!("{e}"));
    assert!(o.all_passed(), "{}", o.summary);
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    // The verdict, the erratum (escaped) and its consequence nested under it.
    assert!(html.contains("1 erratum, 1 of which changes a published result; 1 consequence."), "verdict not shown");
    assert!(html.contains("P11 misprint &#60;test&#62;") || html.contains("P11 misprint &lt;test&gt;"), "erratum not shown escaped");
    let at = html.find("P11 misprint").unwrap();
    let k = html.find("eq. 23, K[1]").expect("consequence shown");
    assert!(k > at && html[at..k].contains("Consequences (1)"), "the consequence is under its erratum");
    assert!(html.contains("The derivation was not run."));
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("1. **[changes a published result] eq. 22, [1][1]: P11 misprint <test>**"), "erratum not in report.md");
    assert!(md.contains("     - **eq. 23, K[1]: gain <not R⁻¹BᵀP>**: 3121 from the printed P"), "consequence not nested in report.md");
}
