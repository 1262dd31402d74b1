//! A restored run continues exactly as the uninterrupted one.

use meniscus::engine::checkpoint::{restore, save};
use meniscus::engine::linear_solver::{Precision, NESTED_DISSECTION_MIN};
use meniscus::Simulation;

use super::support::preset;

fn check(scene: meniscus::Scene, before: usize, after: usize) {
    let mut a = Simulation::new(&scene).unwrap();
    for _ in 0..before {
        a.step().unwrap();
    }
    // The warnings tracker travels too (every field set, as a run that saw a warning).
    a.quality.initial_area = Some(1.25);
    a.quality.initial_contour = Some(1.5);
    a.quality.touched = [true, false, true, false];
    a.quality.initial_walls = Some([false, false, true, false]);
    a.quality.seen.push(meniscus::engine::quality::Warning {
        code: meniscus::engine::quality::WarningCode::ContactLineLost,
        message: "the left half ... at t = 1 s".into(),
        time: 0.75,
        side: Some("y_min".into()),
    });
    let bytes = save(&a);
    let mut b = restore(&bytes).unwrap();
    assert_eq!(a.parts, b.parts);
    assert_eq!(a.quality, b.quality);
    for _ in 0..after {
        a.step().unwrap();
        b.step().unwrap();
    }
    assert_eq!(a.time.to_bits(), b.time.to_bits());
    assert_eq!(a.step, b.step);
    assert_eq!(
        a.parts, b.parts,
        "restored run diverged from the uninterrupted one"
    );
    assert_eq!(a.totals, b.totals);
}

#[test]
fn checkpoint_restore_is_exact_single_phase() {
    check(preset("taylor-green", &[("resolution", "16")]), 7, 6);
}

#[test]
fn checkpoint_restore_is_exact_two_phase_with_walls() {
    check(
        preset("stratified", &[("resolution", "10"), ("jitter", "0.1")]),
        3,
        4,
    );
}

#[test]
fn checkpoint_restore_is_exact_with_the_two_part_pressure() {
    // The static-drop preset solves the pressure in two parts, each system with its own kept LU
    // (`scheme.pressure_stabilisation`): both factored matrices travel in the checkpoint.
    let scene = preset("static-drop", &[("resolution", "8")]);
    assert!(scene.scheme.pressure_stabilisation > 0.0);
    check(scene, 3, 4);
}

#[test]
fn corrupt_checkpoints_are_refused() {
    let sim = Simulation::new(&preset("hydrostatic", &[("resolution", "8")])).unwrap();
    let bytes = save(&sim);
    assert!(restore(&bytes[..bytes.len() / 2]).is_err());
    assert!(restore(b"not a checkpoint").is_err());
    let mut bad = bytes.clone();
    bad[0] = b'X';
    assert!(restore(&bad).is_err());
    // A warning whose code the engine does not know (the same length, so the framing holds).
    let mut sim = sim;
    sim.quality.seen.push(meniscus::engine::quality::Warning {
        code: meniscus::engine::quality::WarningCode::ContactLineLost,
        message: "m".into(),
        time: 0.5,
        side: None,
    });
    let mut bytes = save(&sim);
    assert!(restore(&bytes).is_ok());
    let code = b"contact_line_lost";
    let at = bytes
        .windows(code.len())
        .position(|w| w == code)
        .expect("the code in the checkpoint");
    bytes[at..at + code.len()].copy_from_slice(b"contact_line_gone");
    let e = restore(&bytes).err().expect("an unknown code is refused");
    assert!(e.to_string().contains("contact_line_gone"), "{e}");
}

#[test]
fn checkpoint_restore_is_exact_with_nested_dissection_lus() {
    // A system this large orders its LUs by nested dissection of the particles at the time of
    // the factorisation; the checkpoint carries that order, so the restored LU is the same.
    // Its LUs have single-precision factors (the precision travels in the checkpoint too).
    let scene = preset("static-drop", &[("resolution", "36")]);
    let mut sim = Simulation::new(&scene).unwrap();
    assert!(sim.pressure_system().0.n >= NESTED_DISSECTION_MIN);
    sim.step().unwrap();
    let state = sim.solver_state();
    assert!(state[0].order.is_some());
    assert_eq!(state[0].precision, Precision::Single);
    drop(sim);
    check(scene, 1, 1);
}
