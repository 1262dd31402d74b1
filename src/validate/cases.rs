//! The validation case lists. Targets come from the physics issues (#3 surface tension,
//! #4 wetting); each metric says which. Resolutions are chosen so that the full list runs in
//! about 130 minutes on one core of the 2-core reference machine (72 in the report of
//! 2026-12-22, plus 29 for the container sweep run to rest since session 32 and 27 for the
//! settled and checked drops at 15 and 165 deg since session 34) and the quick
//! list in a few minutes: below R0/dx = 8 (sessile) and W/dx = 16
//! (container) the contact-angle diagnostics find too few contour points to fit a circle, so
//! those are the smallest resolutions used.

use std::collections::BTreeMap;

use serde_json::{json, Value};

use super::{CaseSpec, MetricSpec, Unit};

fn metric(key: &str, unit: Unit, target: f64, source: &str) -> MetricSpec {
    MetricSpec {
        key: key.into(),
        unit,
        target,
        source: source.into(),
    }
}

fn params(p: &[(&str, Value)]) -> BTreeMap<String, Value> {
    p.iter().map(|(k, v)| (k.to_string(), v.clone())).collect()
}

/// The sessile-drop contact angles of the sweep (deg).
pub const SESSILE_ANGLES: [f64; 5] = [30.0, 60.0, 90.0, 120.0, 150.0];

/// The bound on a contact angle at `theta` (deg): 2 deg for 30..150, 4 deg at the
/// extremes (#4), with its source text.
fn angle_bound(theta: f64) -> (f64, &'static str) {
    if (30.0..=150.0).contains(&theta) {
        (2.0, "#4: within 2 deg for 30..150")
    } else {
        (4.0, "#4: within 4 deg at 15 and 165 deg")
    }
}

/// The sessile drop's metrics at `theta` (deg; #4): the worse side's angle (within 2 deg for
/// 30..150, 4 deg outside), the cap's width and height, area.
fn sessile_metrics(theta: f64) -> Vec<MetricSpec> {
    let (target, source) = angle_bound(theta);
    vec![
        metric(
            "contact_angle",
            Unit::Degrees,
            target,
            &format!("{source} (worse of left and right)"),
        ),
        metric(
            "base_width",
            Unit::Relative,
            0.02,
            "#4: base width within 2 % of the cap",
        ),
        metric(
            "height",
            Unit::Relative,
            0.02,
            "#4: height within 2 % of the cap",
        ),
        metric(
            "liquid_area",
            Unit::Relative,
            0.01,
            "#4: area conserved within 1 %",
        ),
    ]
}

/// An oscillating drop from the mode-2 shape start (5 % amplitude, at rest) at kinematic
/// viscosity `nu` (m^2/s), run for `periods` inviscid periods.
fn oscillating_case(
    id: &str,
    title: &str,
    nu: f64,
    periods: f64,
    resolutions: &[f64],
    metrics: Vec<MetricSpec>,
) -> CaseSpec {
    CaseSpec {
        id: id.into(),
        title: title.into(),
        preset: "oscillating-drop".into(),
        params: params(&[
            ("v0", json!(0)),
            ("amplitude", json!(0.05)),
            ("periods", json!(periods)),
            ("kinematic_viscosity", json!(nu)),
        ]),
        resolution_name: "R/dx".into(),
        resolutions: resolutions.to_vec(),
        metrics,
        record_angles: false,
    }
}

/// A sessile drop from a half-disc at `theta` (deg), no gravity, equal densities, the plan's
/// resolutions, `end_times` reference times, with `extra` scene settings: case id
/// `{prefix}-{theta}`, `scheme` appended to the title's description.
fn sessile_case(
    plan: &Plan,
    end_times: f64,
    theta: f64,
    prefix: &str,
    scheme: &str,
    extra: &[(&str, Value)],
) -> CaseSpec {
    let mut p = vec![("theta", json!(theta)), ("end_times", json!(end_times))];
    p.extend_from_slice(extra);
    CaseSpec {
        id: format!("{prefix}-{theta}"),
        title: format!(
            "Sessile drop from a half-disc, theta = {theta} deg, no gravity, equal densities, {end_times} reference times{scheme}: circular cap of the same area"
        ),
        preset: "sessile-drop".into(),
        params: params(&p),
        resolution_name: "R0/dx".into(),
        resolutions: plan.sessile.clone(),
        metrics: sessile_metrics(theta),
        record_angles: true,
    }
}

struct Plan {
    static_drop: Vec<f64>,
    square: Vec<f64>,
    square_end: f64,
    oscillating: Vec<f64>,
    /// The nu = 1e-3 drop's resolutions: the 2 % target needs R/dx 24 (about 25 min on one
    /// core), over the viscous case's budget.
    oscillating_inviscid: Vec<f64>,
    rayleigh_taylor: Vec<f64>,
    sessile: Vec<f64>,
    sessile_angles: Vec<f64>,
    sessile_end_times: f64,
    /// The angles of the settled runs (deg): the sweep's plus the extremes.
    settled_angles: Vec<f64>,
    /// The end time of the settled runs (the preset's scheme run until the drop is at rest, to
    /// read equilibrium figures); `None` leaves those cases out.
    settled_end_times: Option<f64>,
    container: Vec<f64>,
    container_angles: Vec<f64>,
    container_end_times: f64,
    /// The container under gravity (a wide box, W = 10 l_c): resolutions and angles.
    container_gravity: Vec<f64>,
    container_gravity_angles: Vec<f64>,
    container_gravity_end_times: f64,
    /// Sessile drops under gravity besides Bond 1: (Bond number, resolutions).
    sessile_bonds: Vec<(f64, Vec<f64>)>,
}

fn build(plan: Plan) -> Vec<CaseSpec> {
    let mut v = vec![
        CaseSpec {
            id: "static-drop".into(),
            title: "Static drop, R = 0.25, sigma = 1, equal densities, La = 12000, 10 viscous times: Laplace pressure jump sigma / R".into(),
            preset: "static-drop".into(),
            params: params(&[]),
            resolution_name: "R/dx".into(),
            resolutions: plan.static_drop.clone(),
            metrics: vec![
                metric("pressure_jump", Unit::Relative, 0.01, "#3: 1 % at R/dx = 20 (goal 0.3 % at 12.5)"),
                metric("capillary_number", Unit::Absolute, 1e-4, "#3: Ca_sp < 1e-4 after 10 viscous times (goal 1e-6)"),
                metric("liquid_area", Unit::Relative, 0.01, "#3: area conserved within 1 %"),
            ],
            record_angles: false,
        },
        CaseSpec {
            id: "square-drop".into(),
            title: "Square drop a = 0.4 relaxing to a circle, sigma = 1, mu = 0.05, t = end: radius a / sqrt(pi)".into(),
            preset: "square-drop".into(),
            params: params(&[("end", json!(plan.square_end))]),
            resolution_name: "a/(2 dx)".into(),
            resolutions: plan.square.clone(),
            metrics: vec![
                metric("radius", Unit::Relative, 0.01, "#3: final radius within 1 %"),
                metric("pressure_jump", Unit::Relative, 0.02, "#3: pressure jump within 2 %"),
            ],
            record_angles: false,
        },
        oscillating_case(
            "oscillating-drop",
            "Oscillating drop, mode 2, 5 % amplitude, nu = 1e-3, 1.1 periods: 2D inviscid period",
            0.001,
            1.1,
            &plan.oscillating_inviscid,
            vec![
                metric("period", Unit::Relative, 0.02, "#3: period within 2 % (goal 0.5 %)"),
                metric(
                    "period_viscous_box",
                    Unit::Relative,
                    0.02,
                    "#3: within 2 % of the scene's exact period (viscous mode x the box's inertia)",
                ),
            ],
        ),
        oscillating_case(
            "oscillating-drop-viscous",
            "Oscillating drop, mode 2, 5 % amplitude, nu = 0.05 (the Morris start's, Oh = 0.11), 2 periods: the viscous two-fluid normal mode in the 5 R box",
            0.05,
            2.0,
            &plan.oscillating,
            vec![metric(
                "period_viscous_box",
                Unit::Relative,
                0.02,
                "#3: period within 2 % (goal 0.5 %) of the exact viscous mode",
            )],
        ),
        CaseSpec {
            id: "rayleigh-taylor".into(),
            title: "Rayleigh-Taylor, one wavelength (1 m), densities 3 / 1, g = 1, sigma = 0.01, nu = 1e-4, 1 % amplitude, 2 growth times: linear growth rate sqrt(A g k - sigma k^3 / (rho_h + rho_l))".into(),
            preset: "rayleigh-taylor".into(),
            params: params(&[]),
            resolution_name: "particles per wavelength".into(),
            resolutions: plan.rayleigh_taylor.clone(),
            metrics: vec![metric("growth_rate", Unit::Relative, 0.10, "#3: early growth rate within 10 % of linear theory")],
            record_angles: false,
        },
    ];
    // The level-set wall condition (`contact_line` fitted, the preset's default until session
    // 23), side by side with the contact-line force scheme below.
    for &theta in &plan.sessile_angles {
        v.push(sessile_case(
            &plan,
            plan.sessile_end_times,
            theta,
            "sessile",
            ", level-set wall condition (contact_line fitted)",
            &[("scheme.contact_line", json!("fitted"))],
        ));
    }
    // The same drops with the contact-line force scheme, the preset's default (README "Method
    // notes"; issue #4 notes, sessions 9 and 23); its settings spelled out as before.
    for &theta in &plan.sessile_angles {
        v.push(sessile_case(
            &plan,
            plan.sessile_end_times,
            theta,
            "sessile-force",
            ", contact-line force scheme (shifting 0.1, stabilised projection 0.01)",
            &[
                ("scheme.contact_line", json!("force")),
                ("scheme.shifting", json!(0.1)),
                ("scheme.pressure_stabilisation", json!(0.01)),
            ],
        ));
    }
    // Issue #4 case 1 asks for the equilibrium angle: the same drops with the preset's scheme run
    // to its own end time, long enough for the 6-reference-time runs' `not_settled` drops to come
    // to rest (issue #4 notes, session 27), and at the extremes 15 and 165 deg too. The
    // 6-time rows stay: they are Gerris's run length.
    if let Some(end) = plan.settled_end_times {
        for &theta in &plan.settled_angles {
            v.push(sessile_case(
                &plan,
                end,
                theta,
                "sessile-settled",
                ", the preset's scheme (contact-line force), run to rest",
                &[],
            ));
        }
        // The same with the re-initialisation checked against the sampled zero level (and its
        // in-cloud refusal): it keeps the 30 deg spread stable at R0/dx 10 and 12, where the
        // unchecked preset breaks up (issue #4 note, session 29); not the preset's default.
        for &theta in &plan.settled_angles {
            v.push(sessile_case(
                &plan,
                end,
                theta,
                "sessile-checked",
                ", the preset's scheme with re-initialisation check 0.5, run to rest",
                &[("scheme.reinit_check", json!(0.5))],
            ));
        }
    }
    // Issue #4 case 4: the 60 deg drop on the side walls and the ceiling (the same physics
    // rotated), with the preset's scheme (the contact-line force scheme since session 23); only
    // in plans that sweep 60 deg.
    if plan.sessile_angles.contains(&60.0) {
        for (name, side, wall) in [
            ("xmin", 0, "x_min wall"),
            ("xmax", 1, "x_max wall"),
            ("ceiling", 3, "ceiling"),
        ] {
            v.push(sessile_case(
                &plan,
                plan.sessile_end_times,
                60.0,
                &format!("sessile-{name}"),
                &format!(
                    ", on the {wall} (the floor's sessile-force case rotated, the preset's scheme)"
                ),
                &[("side", json!(side))],
            ));
        }
    }
    // Bond 1 (height and width), and the Bond sweep of #4 case 2 around it: a near-cap (0.1)
    // and a puddle (10: height 2 l_c sin(theta / 2) within 2 %), at resolutions that give l_c
    // 4 or more spacings where it matters, with the angles and the area.
    let shape = vec![
        metric(
            "height",
            Unit::Relative,
            0.03,
            "#4: height within 3 % of the Young-Laplace shape",
        ),
        metric(
            "base_width",
            Unit::Relative,
            0.03,
            "#4 (the height target applied to the width)",
        ),
    ];
    let mut sweep = shape.clone();
    sweep.push(metric(
        "contact_angle",
        Unit::Degrees,
        2.0,
        "#4: within 2 deg for 30..150",
    ));
    sweep.push(metric(
        "liquid_area",
        Unit::Relative,
        0.01,
        "#4: area conserved within 1 %",
    ));
    let bonds = std::iter::once((
        "sessile-gravity".to_string(),
        1.0,
        plan.sessile.clone(),
        "",
        shape,
    ))
    .chain(plan.sessile_bonds.iter().map(|(bond, res)| {
        (
            format!("sessile-gravity-bond-{bond}"),
            *bond,
            res.clone(),
            " (angles and base width: the Young-Laplace profile fitted to each half of the interface, drop-shape analysis)",
            sweep.clone(),
        )
    }));
    for (id, bond, resolutions, angles, metrics) in bonds {
        v.push(CaseSpec {
            id,
            title: format!(
                "Sessile drop, theta = 90 deg, Bond number {bond} (gravity towards the wall), density ratio 10, {} reference times, the preset's contact-line force scheme: Young-Laplace shape of the same area{angles}",
                plan.sessile_end_times
            ),
            preset: "sessile-drop".into(),
            params: params(&[
                ("theta", json!(90)),
                ("bond", json!(bond)),
                ("density_out", json!(0.1)),
                ("end_times", json!(plan.sessile_end_times)),
            ]),
            resolution_name: "R0/dx".into(),
            resolutions,
            metrics,
            record_angles: false,
        });
    }
    // Containers without gravity, then under gravity (a wide box: the rise at the walls).
    let no_gravity = plan.container_angles.iter().map(|&t| (t, false));
    let gravity = plan.container_gravity_angles.iter().map(|&t| (t, true));
    for (theta, under_gravity) in no_gravity.chain(gravity) {
        let (angle_target, angle_source) = angle_bound(theta);
        let (id, title, p, resolutions, mut metrics, depth_angle) = if under_gravity {
            (
                format!("container-gravity-{theta}"),
                format!(
                    "Container under gravity, both side walls at {theta} deg, Bond 100 (W = 10 l_c), density ratio 10, a box 0.6 W tall half full, {} reference times, the preset's scheme: the exact first-integral profile of the gap (its rise at the walls 1.3 % below the single-wall l_c sqrt(2 (1 - sin theta))) fitted to each half of the interface (drop-shape analysis): its angles and rise; the depth and its angle (the exact profile's with that depth) from the contact heights read at the walls",
                    plan.container_gravity_end_times
                ),
                params(&[
                    ("theta", json!(theta)),
                    ("bond", json!(100)),
                    ("density_out", json!(0.1)),
                    ("aspect", json!(0.6)),
                    ("fill", json!(0.5)),
                    ("end_times", json!(plan.container_gravity_end_times)),
                ]),
                plan.container_gravity.clone(),
                vec![metric(
                    "meniscus_rise",
                    Unit::Relative,
                    0.05,
                    "#4: the rise at the wall within 5 % (the fitted profile's, against the exact profile of the box, 1.3 % below the single wall's)",
                )],
                "the same bound on the wall angle whose exact profile has the measured depth",
            )
        } else {
            (
                format!("container-{theta}"),
                format!(
                    "Container, both side walls at {theta} deg, no gravity, {} reference times, the preset's scheme (contact-line force, checked re-initialisation): circular meniscus, depth W (1 - sin theta) / (2 cos theta)",
                    plan.container_end_times
                ),
                params(&[
                    ("theta", json!(theta)),
                    ("end_times", json!(plan.container_end_times)),
                ]),
                plan.container.clone(),
                Vec::new(),
                "the same bound on the angle of the cap of chord W and the meniscus depth",
            )
        };
        metrics.extend([
            metric(
                "meniscus_depth",
                Unit::BoxWidth,
                0.01,
                "#4: meniscus depth within 0.01 W",
            ),
            metric("contact_angle", Unit::Degrees, angle_target, angle_source),
            metric(
                "contact_angle_depth",
                Unit::Degrees,
                angle_target,
                depth_angle,
            ),
        ]);
        v.push(CaseSpec {
            id,
            title,
            preset: "container".into(),
            params: p,
            resolution_name: "W/dx".into(),
            resolutions,
            metrics,
            record_angles: false,
        });
    }
    v
}

/// The full case list (docs/VALIDATION.md).
pub fn full_cases() -> Vec<CaseSpec> {
    build(Plan {
        static_drop: vec![8.0, 10.0, 14.0, 20.0],
        square: vec![6.0, 8.0, 10.0],
        square_end: 1.0,
        oscillating: vec![8.0, 10.0, 12.0],
        oscillating_inviscid: vec![8.0, 10.0, 12.0, 24.0],
        rayleigh_taylor: vec![24.0, 36.0, 48.0, 64.0],
        sessile: vec![8.0, 10.0, 12.0],
        sessile_angles: SESSILE_ANGLES.to_vec(),
        sessile_end_times: 6.0,
        settled_angles: [15.0, 30.0, 60.0, 90.0, 120.0, 150.0, 165.0].to_vec(),
        settled_end_times: Some(20.0),
        container: vec![16.0, 20.0, 24.0],
        container_angles: vec![15.0, 30.0, 60.0, 120.0, 150.0, 165.0],
        // The preset's own end: the force scheme's meniscus is still relaxing at 6 (120 deg at
        // W/dx 20: +2.7 deg at 6, +0.8 at 20).
        container_end_times: 20.0,
        // l_c = 4, 5, 6 spacings; the rise at the walls settles within one reference time.
        container_gravity: vec![40.0, 50.0, 60.0],
        container_gravity_angles: vec![30.0, 60.0, 120.0],
        // At W/dx 40 the rise at 60 deg is within 2.8 % from 1.2 reference times on; at 120 deg
        // it is +10 % at 2.4, +3.4 % at 4.8 and +1.5 % at 6.
        container_gravity_end_times: 6.0,
        // Bond 10: l_c = R0 / sqrt(10) is 3.8 / 4.4 / 5.1 spacings at R0/dx 12 / 14 / 16.
        sessile_bonds: vec![(0.1, vec![8.0, 10.0, 12.0]), (10.0, vec![12.0, 14.0, 16.0])],
    })
}

/// The quick case list: every case, smaller resolutions and shorter runs (a few minutes on
/// two cores; the errors are those of the small resolutions and short times).
pub fn quick_cases() -> Vec<CaseSpec> {
    build(Plan {
        static_drop: vec![8.0, 10.0, 12.0],
        square: vec![4.0, 5.0, 6.0],
        square_end: 0.5,
        oscillating: vec![6.0, 7.0, 8.0],
        oscillating_inviscid: vec![6.0, 7.0, 8.0],
        rayleigh_taylor: vec![16.0, 20.0, 24.0],
        sessile: vec![8.0, 9.0, 10.0],
        sessile_angles: vec![30.0, 90.0, 150.0],
        sessile_end_times: 2.0,
        settled_angles: Vec::new(),
        settled_end_times: None,
        container: vec![16.0, 17.0, 18.0],
        container_angles: vec![60.0, 120.0],
        container_end_times: 2.0,
        container_gravity: vec![30.0, 32.0, 34.0],
        container_gravity_angles: vec![60.0],
        container_gravity_end_times: 2.0,
        sessile_bonds: Vec::new(),
    })
}
