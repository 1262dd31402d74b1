//! The run guards (issue #7): a flow with more kinetic energy than the forces can supply, and
//! particle spacings that break the least-squares fits, end the run with the guard named.

use meniscus::engine::guards::{check_spacing, CLUMP, COINCIDENT, HOLE};
use meniscus::engine::neighbours::Neighbours;
use meniscus::engine::particles::{domain_of, initial_particles};
use meniscus::EngineError;
use meniscus::Simulation;

use super::support::preset;

#[test]
fn energy_guard_stops_a_flow_no_force_can_drive() {
    // A static drop (sigma 1, R 0.25: about 1.6 J/m of surface energy) given a solid-body
    // rotation, (omega^2 / 4) int r^2 dA ~ 400 J/m: no force of the scene supplies that, so the
    // next step must stop with the energy guard, at a place, before any NaN.
    let scene = preset("static-drop", &[("resolution", "6"), ("jitter", "0")]);
    let mut sim = Simulation::new(&scene).expect("scene");
    // The budget is taken at the first step (initial velocities count as supplied energy), so
    // the energy appears after it, as in a blow-up.
    sim.step().expect("first step");
    let c = [0.5, 0.5];
    for i in sim.parts.n_wall..sim.parts.len() {
        let x = sim.parts.x[i];
        sim.parts.v[i] = [-100.0 * (x[1] - c[1]), 100.0 * (x[0] - c[0])];
    }
    match sim.step() {
        Err(EngineError::Diverged {
            guard,
            position,
            detail,
            ..
        }) => {
            assert_eq!(guard, "energy", "{detail}");
            let p = position.expect("a place");
            assert!(p.iter().all(|v| v.is_finite()));
        }
        other => panic!("expected the energy guard, got {other:?}"),
    }
    // The same scene at rest runs on.
    let mut sim = Simulation::new(&scene).expect("scene");
    for _ in 0..3 {
        sim.step().expect("a drop at rest is not a blow-up");
    }
}

#[test]
fn spacing_guards_name_coincident_clumped_and_hole() {
    let scene = preset("static-drop", &[("resolution", "8"), ("jitter", "0")]);
    let dom = domain_of(&scene);
    let base = initial_particles(&scene);
    let dx = scene.spacing;
    let h = scene.smoothing_factor * dx;
    let check = |parts: &meniscus::engine::particles::Particles| {
        let mut nb = Neighbours::default();
        nb.build(&dom, &parts.x, h);
        check_spacing(parts, &nb, dx)
    };
    assert_eq!(check(&base), None, "a lattice is well spaced");
    let nw = base.n_wall;
    let mid = nw + base.n_fluid() / 2;
    // Two particles on top of each other.
    let mut p = base.clone();
    p.x[mid + 1] = [p.x[mid][0] + 0.5 * COINCIDENT * dx, p.x[mid][1]];
    assert_eq!(check(&p).map(|f| f.guard), Some("coincident_particles"));
    // One in ten fluid particles pulled next to a neighbour: clumping (one pair is not).
    let mut p = base.clone();
    p.x[mid + 1] = [p.x[mid][0] + 0.5 * CLUMP * dx, p.x[mid][1]];
    assert_eq!(check(&p), None, "one close pair is not clumping");
    for i in (nw..p.len() - 1).step_by(10) {
        let xi = p.x[i];
        let j = (nw..p.len())
            .filter(|&j| j != i)
            .min_by(|&a, &b| {
                let d = |k: usize| (p.x[k][0] - xi[0]).powi(2) + (p.x[k][1] - xi[1]).powi(2);
                d(a).total_cmp(&d(b))
            })
            .expect("a neighbour");
        let xj = p.x[j];
        let f = 0.5 * CLUMP * dx / ((xj[0] - xi[0]).hypot(xj[1] - xi[1]));
        p.x[j] = [xi[0] + f * (xj[0] - xi[0]), xi[1] + f * (xj[1] - xi[1])];
    }
    assert_eq!(check(&p).map(|f| f.guard), Some("clumping"));
    // A hole: every fluid particle within 1.5 HOLE dx of the centre taken out, except one left
    // alone in the middle.
    let c = [
        0.5 * (dom.min[0] + dom.max[0]),
        0.5 * (dom.min[1] + dom.max[1]),
    ];
    let lone = (nw..base.len())
        .min_by(|&a, &b| {
            let d = |k: usize| (base.x[k][0] - c[0]).powi(2) + (base.x[k][1] - c[1]).powi(2);
            d(a).total_cmp(&d(b))
        })
        .expect("a centre particle");
    let xc = base.x[lone];
    let keep: Vec<usize> = (0..base.len())
        .filter(|&i| {
            i < nw
                || i == lone
                || (base.x[i][0] - xc[0]).hypot(base.x[i][1] - xc[1]) >= 1.5 * HOLE * dx
        })
        .collect();
    let mut p = base.clone();
    p.x = keep.iter().map(|&i| base.x[i]).collect();
    p.v = keep.iter().map(|&i| base.v[i]).collect();
    p.p = keep.iter().map(|&i| base.p[i]).collect();
    p.phase = keep.iter().map(|&i| base.phase[i]).collect();
    p.phi = keep.iter().map(|&i| base.phi[i]).collect();
    let f = check(&p).expect("a hole");
    assert_eq!(f.guard, "hole", "{}", f.detail);
    assert!((f.at[0] - xc[0]).abs() < 1e-12 && (f.at[1] - xc[1]).abs() < 1e-12);
}

#[test]
fn projection_guard_resolves_a_runaway_velocity_part() {
    use meniscus::engine::pressure::projection::{next_stabilisation, PROJECTION_GAIN_MAX};
    use meniscus::engine::run::Status;
    // The ladder of stabilisations the guard climbs: 0 -> 0.01 -> 0.1 -> 1, then none.
    assert_eq!(next_stabilisation(0.0), Some(0.01));
    assert_eq!(next_stabilisation(0.01), Some(0.1));
    assert_eq!(next_stabilisation(0.5), Some(1.0));
    assert_eq!(next_stabilisation(1.0), None);
    assert_eq!(PROJECTION_GAIN_MAX, 10.0);
    // The 30 deg half-disc of the force contact-line scheme at R0/dx 12 (seed 0, shifting 0.1,
    // tau 0.01), the run of the sessile-force-30 validation case, to t = 1.5 s of its 6 s (the
    // same steps: the output interval stays 0.15 s). Without the guard the velocity part of the
    // pressure amplified a near-null mode of the stabilised operator next to the wall ahead of
    // the spreading line: the projection multiplied the kinetic energy by 3.6e4 at step 299,
    // 487 m/s, and the energy guard stopped the run (1.9e3 J/m). With it, step 299 is solved
    // again at tau 0.1 and the run goes on. Measured: 1 retry, kinetic energy at most
    // 0.0683 J/m (t = 0.9 s), 0.0494 J/m and max speed 0.234 m/s at the end, contour area
    // -0.004 %.
    let mut scene = preset(
        "sessile-drop",
        &[
            ("theta", "30"),
            ("resolution", "12"),
            ("end_times", "6"),
            ("scheme.contact_line", "\"force\""),
            ("scheme.shifting", "0.1"),
            ("scheme.pressure_stabilisation", "0.01"),
            // The re-initialisation of the recorded run: with the support test (the default
            // since session 45) this run takes another path and never meets the mode.
            ("scheme.reinit_support", "false"),
        ],
    );
    scene.time.end = 1.5;
    scene.output.frames = false;
    let (s, records, sim) = super::support::run_scene(&scene);
    assert_eq!(s.status, Status::Completed, "{:?}", s.reason);
    assert!(
        sim.totals.projection_retries >= 1,
        "the guard did not engage"
    );
    let ke_max = records
        .iter()
        .map(|r| r.get("kinetic_energy").expect("kinetic_energy"))
        .fold(0.0, f64::max);
    let last = records.last().expect("records");
    let v_end = last.get("max_speed").expect("max_speed");
    eprintln!(
        "projection guard: {} retries, max KE {ke_max:.4e} J/m, end max speed {v_end:.4} m/s, area {:+.4e}",
        sim.totals.projection_retries,
        super::support::error_of(&s, "liquid_area")
    );
    assert!(ke_max < 0.08, "{ke_max}");
    assert!(v_end < 0.3, "{v_end}");
    assert!(super::support::error_of(&s, "liquid_area").abs() < 1e-3);
    assert_eq!(
        last.get("projection_retries"),
        Some(sim.totals.projection_retries as f64)
    );
}

#[test]
fn body_force_part_guard_keeps_a_150_degree_drop_at_rest() {
    use meniscus::engine::run::Status;
    // The 150 deg half-disc of the preset (force scheme, R0/dx 10, seed 0) with a contact-line
    // friction of 1 Pa s (5 mu), to t = 6.5 s of its 20 s (the output interval stays 0.5 s, so
    // these are the steps of the whole run). It settles by t = 5 (kinetic energy 4e-6 J/m).
    // Without the body-force part's guard, the compatible operator came close to singular at
    // step 1025 (t = 6.41 s): that part's correction had 1.1e4 times the energy of the force's
    // impulse, the kinetic energy jumped from 2.4e-5 to 3.9 J/m and a contact line was kicked
    // off the wall (9.6e-3 J/m at t = 6.5 s, local angles 177 / 187 deg, lost at t = 8). With it
    // that step is solved again with tau 0.01. Measured: angles +1.23 / +1.29 deg, height
    // -0.32 %, width -4.26 % (the 2 % target missed: issue #4), kinetic energy 3.2e-5 J/m.
    let mut scene = preset(
        "sessile-drop",
        &[
            ("theta", "150"),
            ("resolution", "10"),
            ("scheme.contact_line_friction", "1"),
        ],
    );
    assert_eq!(scene.output.interval, Some(0.5));
    scene.time.end = 6.5;
    scene.output.frames = false;
    let (s, records, _) = super::support::run_scene(&scene);
    assert_eq!(s.status, Status::Completed, "{:?}", s.reason);
    let last = records.last().expect("records");
    let ke = last.get("kinetic_energy").expect("kinetic_energy");
    eprintln!("150 deg drop at rest with the force-part guard: KE {ke:.3e} J/m");
    assert!(ke < 1e-3, "{ke}");
    super::support::assert_errors_within(
        &s,
        &[
            ("contact_angle_left", 1.5),
            ("contact_angle_right", 1.5),
            ("height", 0.005),
            ("base_width", 0.05),
        ],
    );
}

#[test]
fn energy_cap_resolves_a_near_null_mode_under_a_balanced_body_force() {
    use meniscus::engine::run::Status;
    // The stiff suite's Bond 100 drop (90 deg, density ratio 10, R0/dx 8, 3 reference times):
    // the capillary length is 0.82 spacings, so the puddle becomes a film a spacing thick, not a
    // resolved shape (warned). Gravity is balanced by the pressure, so the body-force part of
    // the projection keeps E(w_f) ~ 2e-3 E(dt S F / rho) in regular steps; at step 170
    // (t = 0.79 s) a near-null mode gave it a gain of 285, under the ratio bound of 1000, and the
    // run ended at the energy guard (kinetic energy 179 J/m against a limit of 115). The energy
    // cap (a part that alone adds more than the energy guard lets through is solved again with
    // stabilisation) re-solves that step: measured 1 retry, the run completes with a kinetic
    // energy of 0.027 J/m at t = 3 s.
    let scene = preset(
        "sessile-drop",
        &[
            ("bond", "100"),
            ("density_out", "0.1"),
            ("end_times", "3"),
            ("resolution", "8"),
            ("theta", "90"),
        ],
    );
    let (s, records, _) = super::support::run_scene(&scene);
    assert_eq!(s.status, Status::Completed, "{:?}", s.reason);
    let last = records.last().expect("records");
    let ke = last.get("kinetic_energy").expect("kinetic_energy");
    let retries = last.get("projection_retries").expect("projection_retries");
    eprintln!("Bond 100 film: KE {ke:.3e} J/m at the end, {retries} projection retries");
    assert!(ke < 0.1, "{ke}");
    let peak = records
        .iter()
        .filter_map(|r| r.get("kinetic_energy"))
        .fold(0.0f64, f64::max);
    assert!(peak < 20.0, "peak kinetic energy {peak}");
}

#[test]
fn warnings_name_an_unresolved_capillary_length_a_lost_contact_line_and_lost_liquid() {
    use meniscus::engine::diagnostics::record;
    let codes = |sim: &Simulation| -> Vec<(String, Option<String>)> {
        sim.quality
            .warnings()
            .into_iter()
            .map(|w| (w.code.as_str().to_string(), w.side))
            .collect()
    };
    let observe = |sim: &mut Simulation| {
        let (rec, _) = record(sim);
        let mut q = std::mem::take(&mut sim.quality);
        q.observe(sim, &rec);
        sim.quality = q;
    };
    // Bond 100 at R0/dx 8: l_c = R0 / 10 is 0.82 spacings where the drop meets the floor (the
    // stiff suite's bond-100, whose contour breaks into a film); Bond 1 at the same spacing is
    // 8.2 spacings.
    let steep = preset(
        "sessile-drop",
        &[("bond", "100"), ("density_out", "0.1"), ("resolution", "8")],
    );
    let mut sim = Simulation::new(&steep).expect("scene");
    observe(&mut sim);
    assert_eq!(
        codes(&sim),
        vec![("capillary_length_unresolved".to_string(), None)]
    );
    let w = &sim.quality.warnings()[0];
    assert!(w.message.contains("0.82 spacings"), "{}", w.message);
    let mild = preset("sessile-drop", &[("bond", "1"), ("resolution", "8")]);
    sim = Simulation::new(&mild).expect("scene");
    observe(&mut sim);
    assert!(sim.quality.warnings().is_empty(), "{:?}", codes(&sim));

    // A 90 deg half-disc on the floor, no gravity: at the first record it touches the floor and
    // nothing is wrong.
    let scene = preset("sessile-drop", &[("theta", "90"), ("resolution", "8")]);
    sim = Simulation::new(&scene).expect("scene");
    observe(&mut sim);
    assert!(sim.quality.warnings().is_empty(), "{:?}", codes(&sim));
    assert!(sim.quality.touched[2] && !sim.quality.touched[0]);
    // Lift the liquid of the lowest two spacings into the gas (phase and level set, as a
    // lift-off would), and take one in five of the rest away (as a leaking particle management
    // would): the liquid has left the floor, its particle area fell by more than 5 % and the
    // contour's by more than 15 %.
    let (nw, dx, y0) = (sim.parts.n_wall, sim.dx, sim.domain.min[1]);
    let mut k = 0;
    for i in nw..sim.parts.len() {
        if sim.parts.phase[i] != 0 {
            k += 1;
            if sim.parts.x[i][1] - y0 < 2.0 * dx {
                sim.parts.phase[i] = 0;
                sim.parts.phi[i] = -dx;
            } else if k % 5 == 0 {
                sim.parts.phase[i] = 0;
            }
        }
    }
    sim.time = 0.25;
    observe(&mut sim);
    assert_eq!(
        codes(&sim),
        vec![
            ("liquid_area_changed".to_string(), None),
            ("contour_area_changed".to_string(), None),
            ("contact_line_lost".to_string(), Some("y_min".to_string())),
        ]
    );
    assert!(sim.quality.warnings().iter().all(|w| w.time == 0.25));
    // Seen again later: one entry each, still dated when first seen.
    sim.time = 0.5;
    observe(&mut sim);
    assert_eq!(sim.quality.warnings().len(), 3);
    assert!(sim.quality.warnings().iter().all(|w| w.time == 0.25));
}

#[test]
fn a_drop_that_reaches_a_side_wall_of_its_box_is_warned() {
    use meniscus::engine::diagnostics::record;
    let observe = |sim: &mut Simulation| {
        let (rec, _) = record(sim);
        let mut q = std::mem::take(&mut sim.quality);
        q.observe(sim, &rec);
        sim.quality = q;
    };
    let walls = |sim: &Simulation| -> Vec<Option<String>> {
        sim.quality
            .warnings()
            .into_iter()
            .filter(|w| w.code.as_str() == "wall_reached")
            .map(|w| w.side)
            .collect()
    };
    // A 90 deg half-disc on the floor, R0 from each side wall: at the first record it touches
    // the floor only, and that is the start, not a warning.
    let scene = preset("sessile-drop", &[("theta", "90"), ("resolution", "8")]);
    let mut sim = Simulation::new(&scene).expect("scene");
    observe(&mut sim);
    assert!(
        sim.quality.warnings().is_empty(),
        "{:?}",
        sim.quality.warnings()
    );
    assert_eq!(sim.quality.initial_walls, Some([false, false, true, false]));
    // Liquid next to x_max low on the floor (as an inertial drop spreading past its box, the
    // stiff suite's water-sessile-30): warned once, on x_max only, dated when first seen.
    let (nw, dx, x1) = (sim.parts.n_wall, sim.dx, sim.domain.max[0]);
    for i in nw..sim.parts.len() {
        let p = sim.parts.x[i];
        if x1 - p[0] < 1.5 * dx && p[1] < 2.0 * dx {
            sim.parts.phase[i] = 1;
            sim.parts.phi[i] = 0.5 * dx;
        }
    }
    sim.time = 0.25;
    observe(&mut sim);
    assert_eq!(walls(&sim), vec![Some("x_max".to_string())]);
    sim.time = 0.5;
    observe(&mut sim);
    assert_eq!(walls(&sim), vec![Some("x_max".to_string())]);
    let w = sim.quality.warnings();
    let w = w
        .iter()
        .find(|w| w.code.as_str() == "wall_reached")
        .unwrap();
    assert_eq!(w.time, 0.25);
    assert!(w.message.contains("x_max"), "{}", w.message);
}
