//! Single-phase and stratified flows against exact solutions (CASES.md, single-phase checks).

use meniscus::engine::run::Status;
use meniscus::engine::simulation::stage;

use super::support::{error_of, preset, run_scene};

#[test]
fn hydrostatic_tank_one_phase_stays_at_rest() {
    let scene = preset("hydrostatic", &[("resolution", "12")]);
    let (s, records, _) = run_scene(&scene);
    assert_eq!(s.status, Status::Completed, "{:?}", s.reason);
    let (p, v) = (error_of(&s, "pressure"), error_of(&s, "spurious_speed"));
    eprintln!("hydrostatic: pressure error {p:e} of rho g H, speed {v:e} of sqrt(gH)");
    // Targets 1 % and 1e-6; the compatible projection holds it to round-off.
    assert!(p < 1e-8 && v < 1e-10, "pressure {p:e} speed {v:e}");
    assert!(records.len() == 11);
}

#[test]
fn stratified_two_phase_tank_compatible_holds_classic_does_not() {
    let sets = [("resolution", "16"), ("jitter", "0.1")];
    let (s, _, _) = run_scene(&preset("stratified", &sets));
    assert_eq!(s.status, Status::Completed, "{:?}", s.reason);
    let (p, v) = (error_of(&s, "pressure"), error_of(&s, "spurious_speed"));
    eprintln!("stratified, compatible: pressure {p:e}, speed {v:e}");
    assert!(p < 0.01, "pressure error {p}");
    assert!(v < 1e-9, "spurious speed {v:e}");
    assert!(s.stages.contains(&stage::INTERFACE));
    let mut classic = sets.to_vec();
    classic.push(("scheme.pressure", "\"classic\""));
    let (c, _, _) = run_scene(&preset("stratified", &classic));
    let vc = error_of(&c, "spurious_speed");
    eprintln!("stratified, classic: speed {vc:e}");
    // The classic row cannot hold the two-phase equilibrium (METHOD.md 5a): measured 9e-2.
    assert!(vc > 1e-3, "classic spurious speed {vc:e}");
}

#[test]
fn poiseuille_start_up_matches_the_exact_series() {
    let (s, records, _) = run_scene(&preset("poiseuille", &[("resolution", "20")]));
    assert_eq!(s.status, Status::Completed, "{:?}", s.reason);
    let e = error_of(&s, "velocity");
    eprintln!("poiseuille: max velocity error {e:e} of the centreline speed");
    assert!(e < 0.01, "target 2 %, reached 0.3 %: {e}");
    // Every record, not just the last, is within the bound.
    for r in &records[1..] {
        let err = r.get("velocity_error_max").unwrap() / r.get("centreline_speed_exact").unwrap();
        assert!(err < 0.02, "{err} at t = {}", r.get("time").unwrap());
    }
}

#[test]
fn taylor_green_vortex_decays_at_the_exact_rate() {
    let (s, _, _) = run_scene(&preset("taylor-green", &[]));
    assert_eq!(s.status, Status::Completed, "{:?}", s.reason);
    let r = error_of(&s, "decay_rate");
    let a = error_of(&s, "amplitude");
    eprintln!("taylor-green: decay rate error {r:e}, amplitude error {a:e}");
    assert!(r.abs() < 0.015, "decay rate error {r}");
    assert!(a.abs() < 0.01, "amplitude error {a}");
    // One phase, no gravity, no walls: none of that work ran.
    for st in [stage::GRAVITY, stage::INTERFACE, stage::WALLS] {
        assert!(!s.stages.contains(&st), "{st} ran: {:?}", s.stages);
    }
    assert!(s.stages.contains(&stage::VISCOUS));
}

#[test]
fn taylor_green_vortex_past_one_decay_time() {
    // Lagrangian particles stretch along the hyperbolic points between the vortices. Unshifted,
    // the preset's run diverged (energy guard) at t = 1.03 decay times here (step 103 of 200; at
    // 24 to 48 across at 1.03-1.15), and at 16 across the vortex died without a guard
    // tripping (amplitude -98 % at 5 decay times). With the preset's shifting 0.1, measured at
    // 40 across to 2 decay times: decay rate +0.71 %, amplitude -1.46 % (32 across: +3.3 %,
    // -6.6 %; 24: +13.2 %, -24 %, shifting's own dissipation).
    let (s, _, _) = run_scene(&preset(
        "taylor-green",
        &[("resolution", "40"), ("end_decay", "2")],
    ));
    assert_eq!(s.status, Status::Completed, "{:?}", s.reason);
    let (r, a) = (error_of(&s, "decay_rate"), error_of(&s, "amplitude"));
    eprintln!("taylor-green to 2 decay times: decay rate error {r:e}, amplitude error {a:e}");
    assert!(r.abs() < 0.009, "decay rate error {r}");
    assert!(a.abs() < 0.017, "amplitude error {a}");
}

#[test]
fn viscous_forms_at_low_viscosity_and_small_steps() {
    // nu = 2e-3, 20 across, 260 steps to 0.02 decay times. The filtered (classic) form removes
    // the unresolved part of v every step: measured decay rate 58x the exact one. The
    // incremental form: -1.6 %.
    let run = |form: &str| {
        let (s, _, _) = run_scene(&preset(
            "taylor-green",
            &[
                ("resolution", "20"),
                ("viscosity", "0.002"),
                ("end_decay", "0.02"),
                ("time.dt_max", "0.0005"),
                ("scheme.viscous", &format!("\"{form}\"")),
                // The viscous forms alone: the preset's shifting (since session 42) adds its own
                // dissipation, comparable to nu's here (incremental +4.1 % with it).
                ("scheme.shifting", "0"),
            ],
        ));
        assert_eq!(s.status, Status::Completed, "{:?}", s.reason);
        error_of(&s, "decay_rate")
    };
    let (inc, fil) = (run("incremental"), run("filtered"));
    eprintln!(
        "low-viscosity Taylor-Green decay rate error: incremental {inc:+.3e}, filtered {fil:+.3e}"
    );
    assert!(inc.abs() < 0.025, "incremental {inc}");
    assert!(fil > 20.0, "filtered {fil}");
}

#[test]
fn stages_follow_the_scene() {
    let (s, _, _) = run_scene(&preset(
        "hydrostatic",
        &[("resolution", "8"), ("end", "0.02")],
    ));
    for st in [
        stage::GRAVITY,
        stage::WALLS,
        stage::VISCOUS,
        stage::PRESSURE,
    ] {
        assert!(s.stages.contains(&st), "{st} missing: {:?}", s.stages);
    }
    assert!(!s.stages.contains(&stage::INTERFACE));
    let (s, _, _) = run_scene(&preset(
        "hydrostatic",
        &[
            ("resolution", "8"),
            ("end", "0.02"),
            ("phases.0.viscosity", "0"),
        ],
    ));
    assert!(
        !s.stages.contains(&stage::VISCOUS),
        "inviscid: {:?}",
        s.stages
    );
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let scene = preset(
        "taylor-green",
        &[("resolution", "16"), ("end_decay", "0.1")],
    );
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let (_, _, a) = one.install(|| run_scene(&scene));
    let (_, _, b) = two.install(|| run_scene(&scene));
    assert_eq!(
        a.parts, b.parts,
        "particle state differs between 1 and 2 threads"
    );
}
