//! Built-in scenes: validated cases a user can start from, each with named parameters that have
//! defaults and ranges. A preset is a function of its parameters that returns a [`Scene`]; any
//! other scene field can be overridden afterwards by a dotted path (`time.end=0.5`).

use std::collections::BTreeMap;

use serde::Serialize;
use serde_json::{json, Value};

use super::{Scene, SceneError};

/// A preset parameter.
#[derive(Debug, Clone, Serialize)]
pub struct ParamInfo {
    /// Name used in `--set name=value` and in the service's `params`.
    pub name: &'static str,
    /// Default value.
    pub default: f64,
    /// Smallest accepted value.
    pub min: f64,
    /// Largest accepted value.
    pub max: f64,
    /// What it is, with its unit.
    pub description: &'static str,
}

/// A preset's description.
#[derive(Debug, Clone, Serialize)]
pub struct PresetInfo {
    /// Name, e.g. `hydrostatic`.
    pub name: &'static str,
    /// One line.
    pub description: &'static str,
    /// Parameters.
    pub params: Vec<ParamInfo>,
}

type Builder = fn(&BTreeMap<&'static str, f64>) -> Value;

struct Preset {
    info: fn() -> PresetInfo,
    build: Builder,
}

const fn p(
    name: &'static str,
    default: f64,
    min: f64,
    max: f64,
    description: &'static str,
) -> ParamInfo {
    ParamInfo {
        name,
        default,
        min,
        max,
        description,
    }
}

fn presets() -> Vec<Preset> {
    vec![
        Preset {
            info: || PresetInfo {
                name: "hydrostatic",
                description:
                    "One fluid at rest in a closed box under gravity: p = rho g depth, v = 0",
                params: vec![
                    p(
                        "resolution",
                        20.0,
                        8.0,
                        400.0,
                        "particles across the height",
                    ),
                    p("height", 1.0, 1e-4, 1e3, "tank height H (m)"),
                    p("density", 1000.0, 1e-3, 1e5, "density (kg/m^3)"),
                    p("viscosity", 1.0, 0.0, 1e3, "dynamic viscosity (Pa s)"),
                    p("gravity", 9.81, 1e-3, 1e3, "gravity magnitude (m/s^2)"),
                    p("end", 0.2, 1e-6, 1e4, "end time (s)"),
                ],
            },
            build: |a| {
                let h = a["height"];
                json!({
                    "name": "hydrostatic",
                    "domain": {"min": [0.0, 0.0], "max": [h, h]},
                    "boundaries": {"x_min": {"type": "wall"}, "x_max": {"type": "wall", "slip": "free_slip"},
                                   "y_min": {"type": "wall"}, "y_max": {"type": "wall"}},
                    "spacing": h / a["resolution"],
                    "phases": [{"name": "water", "density": a["density"], "viscosity": a["viscosity"]}],
                    "gravity": [0.0, -a["gravity"]],
                    "time": {"end": a["end"], "cfl": 0.2},
                    "output": {"interval": a["end"] / 10.0},
                    "case": {"type": "hydrostatic"}
                })
            },
        },
        Preset {
            info: || {
                PresetInfo {
                name: "stratified",
                description: "Two fluids at rest, heavy below, in a closed box under gravity (no surface tension)",
                params: vec![
                    p("resolution", 20.0, 8.0, 400.0, "particles across the height"),
                    p("height", 1.0, 1e-4, 1e3, "tank height H (m)"),
                    p("density_light", 500.0, 1e-3, 1e5, "upper fluid density (kg/m^3)"),
                    p("density_heavy", 1000.0, 1e-3, 1e5, "lower fluid density (kg/m^3)"),
                    p("viscosity", 1.0, 1e-6, 1e3, "dynamic viscosity of both (Pa s)"),
                    p("gravity", 9.81, 1e-3, 1e3, "gravity magnitude (m/s^2)"),
                    p("end", 0.2, 1e-6, 1e4, "end time (s)"),
                ],
            }
            },
            build: |a| {
                let h = a["height"];
                json!({
                    "name": "stratified",
                    "domain": {"min": [0.0, 0.0], "max": [h, h]},
                    "boundaries": {"x_min": {"type": "wall"}, "x_max": {"type": "wall"},
                                   "y_min": {"type": "wall"}, "y_max": {"type": "wall"}},
                    "spacing": h / a["resolution"],
                    "phases": [{"name": "light", "density": a["density_light"], "viscosity": a["viscosity"]},
                               {"name": "heavy", "density": a["density_heavy"], "viscosity": a["viscosity"]}],
                    "regions": [{"phase": "heavy", "shape": {"type": "rectangle", "min": [0.0, 0.0], "max": [h, 0.5 * h]}}],
                    "gravity": [0.0, -a["gravity"]],
                    "time": {"end": a["end"], "cfl": 0.2},
                    "output": {"interval": a["end"] / 10.0},
                    "case": {"type": "hydrostatic"}
                })
            },
        },
        Preset {
            info: || {
                PresetInfo {
                name: "poiseuille",
                description: "Start-up of plane Poiseuille flow between no-slip walls, driven by a body force along x",
                params: vec![
                    p("resolution", 20.0, 8.0, 400.0, "particles across the channel"),
                    p("width", 1.0, 1e-6, 1e3, "channel width W (m)"),
                    p("density", 1.0, 1e-3, 1e5, "density (kg/m^3)"),
                    p("viscosity", 1.0, 1e-6, 1e3, "dynamic viscosity (Pa s)"),
                    p("force", 1.0, 1e-6, 1e6, "body force per unit mass along x (m/s^2)"),
                    p("end_viscous_times", 0.25, 1e-3, 10.0, "end time in units of W^2 / nu"),
                ],
            }
            },
            build: |a| {
                let w = a["width"];
                let nu = a["viscosity"] / a["density"];
                let tv = w * w / nu;
                let end = a["end_viscous_times"] * tv;
                json!({
                    "name": "poiseuille",
                    "domain": {"min": [0.0, 0.0], "max": [w, w]},
                    "boundaries": {"x_min": {"type": "periodic"}, "x_max": {"type": "periodic"},
                                   "y_min": {"type": "wall"}, "y_max": {"type": "wall"}},
                    "spacing": w / a["resolution"],
                    "phases": [{"name": "fluid", "density": a["density"], "viscosity": a["viscosity"]}],
                    "gravity": [a["force"], 0.0],
                    "time": {"end": end, "cfl": 0.2, "dt_max": 5e-4 * tv},
                    "output": {"interval": end / 10.0},
                    "case": {"type": "poiseuille"}
                })
            },
        },
        Preset {
            info: || PresetInfo {
                name: "taylor-green",
                description: "Taylor-Green vortex in a periodic box, decaying as exp(-2 nu k^2 t)",
                params: vec![
                    p("resolution", 40.0, 12.0, 400.0, "particles across the box"),
                    p("length", 1.0, 1e-6, 1e3, "box side L (m)"),
                    p("density", 1.0, 1e-3, 1e5, "density (kg/m^3)"),
                    p("viscosity", 0.05, 1e-6, 1e3, "dynamic viscosity (Pa s)"),
                    p("amplitude", 1.0, 1e-6, 1e3, "velocity amplitude U (m/s)"),
                    p(
                        "end_decay",
                        0.5,
                        0.01,
                        5.0,
                        "end time in units of 1 / (2 nu k^2)",
                    ),
                ],
            },
            build: |a| {
                let l = a["length"];
                let nu = a["viscosity"] / a["density"];
                let k = 2.0 * std::f64::consts::PI / l;
                let td = 1.0 / (2.0 * nu * k * k);
                let end = a["end_decay"] * td;
                json!({
                    "name": "taylor-green",
                    "domain": {"min": [0.0, 0.0], "max": [l, l]},
                    "boundaries": {"x_min": {"type": "periodic"}, "x_max": {"type": "periodic"},
                                   "y_min": {"type": "periodic"}, "y_max": {"type": "periodic"}},
                    "spacing": l / a["resolution"],
                    "phases": [{"name": "fluid", "density": a["density"], "viscosity": a["viscosity"]}],
                    "initial_velocity": {"type": "taylor_green", "amplitude": a["amplitude"]},
                    "time": {"end": end, "cfl": 0.2, "dt_max": td / 100.0},
                    "output": {"interval": end / 10.0},
                    // Lagrangian particles stretch along the hyperbolic points between the
                    // vortices: without shifting the run diverged (energy guard) at t = 1.03-1.15
                    // decay times at 24-48 across. Shifting 0.1 completes them (40 across, 2
                    // decay times: decay rate +0.71 %; 24 across +13 %, its own dissipation); at
                    // the default 40 across and 0.5 decay times it costs 0.1 % of decay rate
                    // (+0.98 % against +0.88 %). Weaker shifting (0.02, 0.05) still diverged at
                    // 24 or 40 across (issue #7 note, session 42).
                    "scheme": {"shifting": 0.1},
                    "case": {"type": "taylor_green"}
                })
            },
        },
        Preset {
            info: || PresetInfo {
                name: "static-drop",
                description:
                    "A circular drop at rest in a closed box, no gravity: p_in - p_out = sigma / R",
                params: vec![
                    p("resolution", 10.0, 4.0, 80.0, "R / dx"),
                    p(
                        "radius",
                        0.25,
                        1e-6,
                        1e3,
                        "drop radius R (m); the box is 4 R wide",
                    ),
                    p("sigma", 1.0, 1e-6, 1e3, "surface tension (N/m)"),
                    p("density_in", 1.0, 1e-3, 1e5, "drop density (kg/m^3)"),
                    p("density_out", 1.0, 1e-3, 1e5, "outer density (kg/m^3)"),
                    p(
                        "viscosity_in",
                        6.454972e-3,
                        1e-8,
                        1e3,
                        "drop viscosity (Pa s); default La = 12000",
                    ),
                    p(
                        "viscosity_out",
                        6.454972e-3,
                        1e-8,
                        1e3,
                        "outer viscosity (Pa s)",
                    ),
                    p(
                        "viscous_times",
                        10.0,
                        0.01,
                        1e4,
                        "end time in units of mu_max R / sigma",
                    ),
                    p("jitter", 0.2, 0.0, 0.4, "initial jitter (fraction of dx)"),
                ],
            },
            build: |a| {
                let r = a["radius"];
                let l = 4.0 * r;
                let mu = a["viscosity_in"].max(a["viscosity_out"]);
                let end = a["viscous_times"] * mu * r / a["sigma"];
                json!({
                    "name": "static-drop",
                    "domain": {"min": [0.0, 0.0], "max": [l, l]},
                    "spacing": r / a["resolution"],
                    "phases": [{"name": "outer", "density": a["density_out"], "viscosity": a["viscosity_out"]},
                               {"name": "drop", "density": a["density_in"], "viscosity": a["viscosity_in"]}],
                    "regions": [{"phase": "drop", "shape": {"type": "circle", "center": [0.5 * l, 0.5 * l], "radius": r}}],
                    "surface_tension": a["sigma"],
                    "time": {"end": end, "cfl": 0.2},
                    "output": {"interval": end / 20.0},
                    "jitter": a["jitter"],
                    // The velocity part of the pressure with the stabilised operator (see
                    // `scheme.pressure_stabilisation`): with the filtered viscous rows the
                    // compatible projection amplified an isolated particle-scale mode of the
                    // jittered cloud by 1.14 per step at R/dx 20 (Ca 1.1e-3 after 10 viscous
                    // times; 2.6e-6 with it). Not the engine default: the moving contact lines
                    // of the wetting cases change by degrees under any perturbation of the
                    // pressure solve (60 deg from a half-disc: +2.0 / +1.2 deg unsplit,
                    // +1.9 / +7.4 deg split with tau = 1e-7).
                    "scheme": {"pressure_stabilisation": 0.01},
                    "case": {"type": "static_drop"}
                })
            },
        },
        Preset {
            info: || PresetInfo {
                name: "square-drop",
                description: "A square drop relaxing to a circle of the same area, no gravity",
                params: vec![
                    p("resolution", 10.0, 4.0, 80.0, "a / (2 dx), a the side"),
                    p("side", 0.4, 1e-6, 1e3, "side a (m); the box is 2.5 a wide"),
                    p("sigma", 1.0, 1e-6, 1e3, "surface tension (N/m)"),
                    p("density_in", 1.0, 1e-3, 1e5, "drop density (kg/m^3)"),
                    p("density_out", 1.0, 1e-3, 1e5, "outer density (kg/m^3)"),
                    p(
                        "viscosity",
                        0.05,
                        1e-8,
                        1e3,
                        "viscosity of both phases (Pa s)",
                    ),
                    p("end", 1.0, 1e-6, 1e4, "end time (s)"),
                ],
            },
            build: |a| {
                let side = a["side"];
                let l = 2.5 * side;
                let c = 0.5 * l;
                json!({
                    "name": "square-drop",
                    "domain": {"min": [0.0, 0.0], "max": [l, l]},
                    "spacing": 0.5 * side / a["resolution"],
                    "phases": [{"name": "outer", "density": a["density_out"], "viscosity": a["viscosity"]},
                               {"name": "drop", "density": a["density_in"], "viscosity": a["viscosity"]}],
                    "regions": [{"phase": "drop", "shape": {"type": "rectangle", "min": [c - 0.5 * side, c - 0.5 * side], "max": [c + 0.5 * side, c + 0.5 * side]}}],
                    "surface_tension": a["sigma"],
                    "time": {"end": a["end"], "cfl": 0.2},
                    "output": {"interval": a["end"] / 20.0},
                    "jitter": 0.1,
                    "case": {"type": "square_drop"}
                })
            },
        },
        Preset {
            info: || PresetInfo {
                name: "oscillating-drop",
                description:
                    "Mode-2 oscillation of a drop (Morris start, or an ellipse with amplitude > 0)",
                params: vec![
                    p("resolution", 10.0, 4.0, 80.0, "R / dx"),
                    p(
                        "radius",
                        0.2,
                        1e-6,
                        1e3,
                        "radius R (m); the box is 5 R wide",
                    ),
                    p("sigma", 1.0, 1e-6, 1e3, "surface tension (N/m)"),
                    p("density_in", 1.0, 1e-3, 1e5, "drop density (kg/m^3)"),
                    p("density_out", 1.0, 1e-3, 1e5, "outer density (kg/m^3)"),
                    p(
                        "kinematic_viscosity",
                        0.05,
                        1e-8,
                        1e3,
                        "nu of both phases (m^2/s)",
                    ),
                    p(
                        "v0",
                        10.0,
                        0.0,
                        1e3,
                        "Morris velocity amplitude V0 (m/s); 0 for a shape start",
                    ),
                    p(
                        "amplitude",
                        0.0,
                        0.0,
                        0.3,
                        "mode-2 radius perturbation (fraction of R)",
                    ),
                    p("periods", 3.0, 0.5, 50.0, "end time in exact periods"),
                ],
            },
            build: |a| {
                let r = a["radius"];
                let l = 5.0 * r;
                let c = 0.5 * l;
                let omega =
                    (6.0 * a["sigma"] / (r.powi(3) * (a["density_in"] + a["density_out"]))).sqrt();
                let period = 2.0 * std::f64::consts::PI / omega;
                let end = a["periods"] * period;
                let eps = a["amplitude"];
                let shape = if eps > 0.0 {
                    json!({"type": "ellipse", "center": [c, c], "radii": [r * (1.0 + eps), r / (1.0 + eps)]})
                } else {
                    json!({"type": "circle", "center": [c, c], "radius": r})
                };
                let nu = a["kinematic_viscosity"];
                json!({
                    "name": "oscillating-drop",
                    "domain": {"min": [0.0, 0.0], "max": [l, l]},
                    "spacing": r / a["resolution"],
                    "phases": [{"name": "outer", "density": a["density_out"], "viscosity": nu * a["density_out"]},
                               {"name": "drop", "density": a["density_in"], "viscosity": nu * a["density_in"]}],
                    "regions": [{"phase": "drop", "shape": shape}],
                    "initial_velocity": {"type": "morris", "center": [c, c], "v0": a["v0"], "r0": 0.25 * r},
                    "surface_tension": a["sigma"],
                    "time": {"end": end, "cfl": 0.2},
                    "output": {"interval": period / 40.0},
                    "jitter": 0.1,
                    // Undamped dynamics: the filtered viscous form damps resolved motion at a
                    // rate that grows as 1/dt (see `scheme.viscous`). The incremental form keeps
                    // the cloud's particle-scale noise, which shifting regularises: without it
                    // the drop blows up at R/dx = 12 (equal densities) and at density ratio 100.
                    // phi relaxes towards a distance every step (threshold 0, a tenth of the
                    // correction): a full re-initialisation at once stiffens the restoring
                    // force in one step and pumped energy into the mode (+17-50 % per period
                    // at R/dx 12-8; see `scheme.reinit_relaxation`).
                    // The surface force on each particle's own phase (`scheme.colour`): the
                    // Shepard colour's second smoothing over h made the period's first-order
                    // error a third larger (R/dx 12, nu 1e-3: +6.5 against +4.4 % of the
                    // viscous mode in the box). The velocity filter (`scheme.velocity_filter`)
                    // keeps the particle-scale noise of the incremental form from growing
                    // (without it R/dx 12 gains 15 % kinetic energy per period and R/dx 24
                    // diverged at 0.8 periods). Issue #3 note of session 19.
                    "scheme": {"viscous": "incremental", "shifting": 0.1,
                               "reinit_threshold": 0.0, "reinit_relaxation": 0.1,
                               "colour": "phase", "velocity_filter": 0.3},
                    "case": {"type": "oscillating_drop"}
                })
            },
        },
        Preset {
            info: || {
                PresetInfo {
                name: "rayleigh-taylor",
                description: "Heavy fluid above light, one interface wavelength perturbed, with surface tension: linear growth (or, below the cut-off wavelength, none)",
                params: vec![
                    p("resolution", 24.0, 8.0, 200.0, "particles per wavelength"),
                    p("wavelength", 1.0, 1e-6, 1e3, "perturbation wavelength (m); the box is 1 x 2 wavelengths"),
                    p("amplitude", 0.01, 1e-6, 0.1, "initial amplitude (fraction of the wavelength)"),
                    p("density_heavy", 3.0, 1e-3, 1e5, "upper fluid density (kg/m^3)"),
                    p("density_light", 1.0, 1e-3, 1e5, "lower fluid density (kg/m^3)"),
                    p("kinematic_viscosity", 1e-4, 1e-8, 10.0, "nu of both fluids (m^2/s)"),
                    p("gravity", 1.0, 1e-3, 1e3, "gravity magnitude (m/s^2)"),
                    p("sigma", 0.01, 0.0, 1e3, "surface tension (N/m)"),
                    p("end_growth_times", 2.0, 0.1, 20.0, "end time in units of 1 / sqrt(A g k)"),
                ],
            }
            },
            build: |a| {
                let l = a["wavelength"];
                let k = std::f64::consts::TAU / l;
                let (rh, rl) = (a["density_heavy"], a["density_light"]);
                let atwood = (rh - rl) / (rh + rl);
                let t0 = 1.0 / (atwood * a["gravity"] * k).sqrt();
                let end = a["end_growth_times"] * t0;
                let nu = a["kinematic_viscosity"];
                json!({
                    "name": "rayleigh-taylor",
                    "domain": {"min": [0.0, 0.0], "max": [l, 2.0 * l]},
                    "boundaries": {"x_min": {"type": "periodic"}, "x_max": {"type": "periodic"},
                                   "y_min": {"type": "wall", "slip": "free_slip"}, "y_max": {"type": "wall", "slip": "free_slip"}},
                    "spacing": l / a["resolution"],
                    "phases": [{"name": "heavy", "density": rh, "viscosity": nu * rh},
                               {"name": "light", "density": rl, "viscosity": nu * rl}],
                    "regions": [{"phase": "light", "shape": {"type": "wave", "level": l, "amplitude": a["amplitude"] * l, "wavelength": l}}],
                    "gravity": [0.0, -a["gravity"]],
                    "surface_tension": a["sigma"],
                    "time": {"end": end, "cfl": 0.2},
                    "output": {"interval": end / 40.0},
                    "jitter": 0.1,
                    "case": {"type": "rayleigh_taylor"}
                })
            },
        },
        Preset {
            info: || {
                PresetInfo {
                name: "sessile-drop",
                description: "A drop on a wall relaxing to its contact angle: a cap of the same area (no gravity), or the Young-Laplace shape (bond > 0)",
                params: vec![
                    p("theta", 60.0, 1.0, 179.0, "contact angle of the wall (deg, inside the drop)"),
                    p("initial_angle", 90.0, 10.0, 170.0, "angle of the initial cap (deg); 90 is a half-disc"),
                    p("radius", 1.0, 1e-6, 1e3, "radius R0 of the half-disc of the same area (m)"),
                    p("resolution", 12.0, 4.0, 200.0, "R0 / dx"),
                    p("sigma", 1.0, 1e-6, 1e3, "surface tension (N/m)"),
                    p("density_in", 1.0, 1e-3, 1e5, "drop density (kg/m^3)"),
                    p("density_out", 1.0, 1e-3, 1e5, "outer density (kg/m^3)"),
                    p("viscosity_in", 0.2, 1e-8, 1e3, "drop viscosity (Pa s)"),
                    p("viscosity_out", 0.2, 1e-8, 1e3, "outer viscosity (Pa s)"),
                    p("bond", 0.0, 0.0, 100.0, "Bond number (rho_in - rho_out) g R0^2 / sigma, gravity towards the wall"),
                    p("side", 2.0, 0.0, 3.0, "wall: 0 x_min, 1 x_max, 2 y_min (floor), 3 y_max (ceiling)"),
                    p("margin", 1.0, 0.25, 20.0, "clearance along the wall between the widest expected base (start, equilibrium cap, puddle) and each end of the box, in R0; an inertial drop (small Oh) overshoots its equilibrium base"),
                    p("end_times", 20.0, 0.1, 1e4, "end time in units of max(mu_in R0 / sigma, sqrt(rho_in R0^3 / sigma))"),
                ],
            }
            },
            build: |a| {
                let r0 = a["radius"];
                let area = 0.5 * std::f64::consts::PI * r0 * r0;
                let cap = |deg: f64| {
                    let t = deg.to_radians();
                    let r = (area / (t - t.sin() * t.cos())).sqrt();
                    (r, t)
                };
                let (rf, tf) = cap(a["theta"]);
                let (w_f, h_f) = (2.0 * rf * tf.sin(), rf * (1.0 - tf.cos()));
                let (ri, ti) = cap(a["initial_angle"]);
                let (w_i, h_i) = (
                    2.0 * ri
                        * ti.sin().max(if ti > std::f64::consts::FRAC_PI_2 {
                            1.0
                        } else {
                            0.0
                        }),
                    ri * (1.0 - ti.cos()),
                );
                // Under gravity a drop taller than the puddle height H_p = 2 l_c sin(theta / 2)
                // (CASES.md) flattens to a puddle of base about area / H_p + 2 l_c (the rounded
                // ends: Bond 10 at 90 deg, exact 3.96 R0 against area / H_p = 3.52 R0).
                let sigma = a["sigma"];
                let (rho_in, rho_out) = (a["density_in"], a["density_out"]);
                let bond = a["bond"];
                let w_g = if bond > 0.0 {
                    let l_c = r0 / bond.sqrt();
                    let h_p = 2.0 * l_c * (0.5 * tf).sin();
                    if h_p < h_f {
                        area / h_p + 2.0 * l_c
                    } else {
                        0.0
                    }
                } else {
                    0.0
                };
                // Along the wall: the widest of the start, the end and the puddle, plus `margin`
                // R0 each side (the water drop of the stiff suite spreading from 90 to 30 deg at
                // Oh 0.004 overshoots its 4.2 R0 base into the ends of a 6.2 R0 box: issue #7
                // note, session 31); away from it: the taller plus 1.2 R0.
                let along = w_f.max(w_i).max(w_g).max(2.0 * r0) + 2.0 * a["margin"] * r0;
                let normal = h_f.max(h_i).max(r0) + 1.2 * r0;
                let side = a["side"].round() as usize;
                // The circle's centre sits -R cos(theta0) from the wall, mid-wall.
                let off = -ri * ti.cos();
                let (lx, ly, center) = match side {
                    0 => (normal, along, [off, 0.5 * along]),
                    1 => (normal, along, [normal - off, 0.5 * along]),
                    3 => (along, normal, [0.5 * along, normal - off]),
                    _ => (along, normal, [0.5 * along, off]),
                };
                let t_ref =
                    (a["viscosity_in"] * r0 / sigma).max((rho_in * r0.powi(3) / sigma).sqrt());
                let end = a["end_times"] * t_ref;
                // Bond number on the density difference; with equal densities (where gravity
                // does not shape the drop) on the drop's density.
                let drho = if rho_in - rho_out > 1e-9 * rho_in {
                    rho_in - rho_out
                } else {
                    rho_in
                };
                let g = a["bond"] * sigma / (drho * r0 * r0);
                let inward = [[-1.0, 0.0], [1.0, 0.0], [0.0, -1.0], [0.0, 1.0]][side.min(3)];
                let names = ["x_min", "x_max", "y_min", "y_max"];
                let mut bounds = serde_json::Map::new();
                for (k, nm) in names.iter().enumerate() {
                    let b = if k == side {
                        json!({"type": "wall", "contact_angle_deg": a["theta"]})
                    } else {
                        json!({"type": "wall"})
                    };
                    bounds.insert(nm.to_string(), b);
                }
                let mut scene = json!({
                    "name": "sessile-drop",
                    "domain": {"min": [0.0, 0.0], "max": [lx, ly]},
                    "boundaries": bounds,
                    "spacing": r0 / a["resolution"],
                    "phases": [{"name": "outer", "density": rho_out, "viscosity": a["viscosity_out"]},
                               {"name": "drop", "density": rho_in, "viscosity": a["viscosity_in"]}],
                    "regions": [{"phase": "drop", "shape": {"type": "circle", "center": center, "radius": ri}}],
                    "surface_tension": sigma,
                    "time": {"end": end, "cfl": 0.2},
                    "output": {"interval": end / 40.0},
                    "jitter": 0.1,
                    // The contact angle by the unbalanced Young force at each contact point
                    // (`contact_line` force): from the half-disc at R0/dx 10 it reaches 45,
                    // 60, 90, 120 and 135 deg within 0.9 deg and 150 within 2.7, where the
                    // level-set wall condition (`contact_line` fitted) stalls 17 deg short at
                    // 45 and 9 at 135 and lifts off at 150 (issue #4 note, session 23).
                    // A moving contact line clumps the cloud next to it: particle shifting
                    // keeps it regular and the stabilised projection keeps the shifted
                    // cloud's near-null pressure modes down (issue #4 note, session 20).
                    "scheme": {"contact_line": "force", "shifting": 0.1,
                               "pressure_stabilisation": 0.01},
                    "case": {"type": "sessile_drop"}
                });
                if g > 0.0 {
                    scene["gravity"] = json!([g * inward[0], g * inward[1]]);
                }
                scene
            },
        },
        Preset {
            info: || {
                PresetInfo {
                name: "container",
                description: "Liquid in the lower part of a box whose side walls impose theta: the meniscus becomes a circular arc (no gravity) or the first-integral profile (bond > 0)",
                params: vec![
                    p("theta", 60.0, 1.0, 179.0, "contact angle of both side walls (deg, inside the liquid)"),
                    p("width", 1.0, 1e-6, 1e3, "box width W (m)"),
                    p("aspect", 1.2, 0.3, 4.0, "box height over its width W"),
                    p("fill", 0.45, 0.2, 0.6, "initial liquid level (fraction of the box height)"),
                    p("resolution", 24.0, 8.0, 400.0, "W / dx"),
                    p("sigma", 1.0, 1e-6, 1e3, "surface tension (N/m)"),
                    p("density_in", 1.0, 1e-3, 1e5, "liquid density (kg/m^3)"),
                    p("density_out", 1.0, 1e-3, 1e5, "gas density (kg/m^3)"),
                    p("viscosity_in", 0.2, 1e-8, 1e3, "liquid viscosity (Pa s)"),
                    p("viscosity_out", 0.2, 1e-8, 1e3, "gas viscosity (Pa s)"),
                    p("bond", 0.0, 0.0, 1000.0, "Bond number (rho_in - rho_out) g W^2 / sigma = (W / l_c)^2, gravity along -y"),
                    p("end_times", 20.0, 0.1, 1e4, "end time in units of max(mu_in W / sigma, sqrt(rho_in W^3 / sigma))"),
                ],
            }
            },
            build: |a| {
                let w = a["width"];
                let ly = a["aspect"] * w;
                let sigma = a["sigma"];
                let t_ref = (a["viscosity_in"] * w / sigma)
                    .max((a["density_in"] * w.powi(3) / sigma).sqrt());
                let end = a["end_times"] * t_ref;
                let wall = json!({"type": "wall", "contact_angle_deg": a["theta"]});
                // Bond number on the density difference (on the liquid's density when the two
                // are equal, as for the sessile drop).
                let (rho_in, rho_out) = (a["density_in"], a["density_out"]);
                let drho = if rho_in - rho_out > 1e-9 * rho_in {
                    rho_in - rho_out
                } else {
                    rho_in
                };
                let g = a["bond"] * sigma / (drho * w * w);
                let mut scene = json!({
                    "name": "container",
                    "domain": {"min": [0.0, 0.0], "max": [w, ly]},
                    "boundaries": {"x_min": wall, "x_max": wall, "y_min": {"type": "wall"}, "y_max": {"type": "wall"}},
                    "spacing": w / a["resolution"],
                    "phases": [{"name": "gas", "density": a["density_out"], "viscosity": a["viscosity_out"]},
                               {"name": "liquid", "density": a["density_in"], "viscosity": a["viscosity_in"]}],
                    "regions": [{"phase": "liquid", "shape": {"type": "rectangle", "min": [-w, -w], "max": [2.0 * w, a["fill"] * ly]}}],
                    "surface_tension": sigma,
                    "time": {"end": end, "cfl": 0.2},
                    "output": {"interval": end / 40.0},
                    "jitter": 0.1,
                    // The sessile drop's contact-line force scheme, shifting and stabilised
                    // projection, with the checked re-initialisation: at W/dx 20, 20 reference
                    // times, 30 .. 150 deg end within 2.4 deg (45: -2.33, the others within 1.1)
                    // and 0.009 W, where the level-set wall condition (the engine's default)
                    // diverges at 30 and 150 deg, and at W/dx 40 by t = 0.26 (issue #4 note,
                    // session 32).
                    "scheme": {"contact_line": "force", "shifting": 0.1,
                               "pressure_stabilisation": 0.01, "reinit_check": 0.5},
                    "case": {"type": "container"}
                });
                if g > 0.0 {
                    scene["gravity"] = json!([0.0, -g]);
                }
                scene
            },
        },
    ]
}

/// All presets with their parameters.
pub fn list() -> Vec<PresetInfo> {
    presets().iter().map(|p| (p.info)()).collect()
}

/// Build a preset. `params` holds preset parameters (by name) and, for anything else, dotted
/// scene paths (`jitter`, `time.end`, `phases.0.viscosity`) whose JSON value replaces the preset's.
pub fn build(name: &str, params: &BTreeMap<String, Value>) -> Result<Scene, SceneError> {
    let all = presets();
    let preset = all
        .iter()
        .find(|p| (p.info)().name == name)
        .ok_or_else(|| {
            let names: Vec<_> = all.iter().map(|p| (p.info)().name).collect();
            SceneError::new(
                "preset",
                format!("unknown preset '{name}' (known: {})", names.join(", ")),
            )
        })?;
    let info = (preset.info)();
    let mut values: BTreeMap<&'static str, f64> =
        info.params.iter().map(|q| (q.name, q.default)).collect();
    let mut overrides = Vec::new();
    for (key, value) in params {
        if let Some(q) = info.params.iter().find(|q| q.name == key) {
            let field = format!("params.{key}");
            let v = value
                .as_f64()
                .or_else(|| value.as_str().and_then(|s| s.parse::<f64>().ok()))
                .ok_or_else(|| SceneError::new(&field, "must be a number"))?;
            if !v.is_finite() || v < q.min || v > q.max {
                return Err(SceneError::new(
                    field,
                    format!("must be between {} and {}, got {v}", q.min, q.max),
                ));
            }
            values.insert(q.name, v);
        } else {
            // Anything else is a scene path; the scene parser refuses a field that does not exist.
            overrides.push((key.clone(), value.clone()));
        }
    }
    let mut doc = (preset.build)(&values);
    let keys: Vec<String> = overrides.iter().map(|(k, _)| k.clone()).collect();
    for (path, value) in overrides {
        set_path(&mut doc, &path, value)?;
    }
    // An error in an overridden field is reported as the parameter the caller gave.
    Scene::from_value(doc).map_err(|e| {
        let dotted = e.field.replace('[', ".").replace(']', "");
        if keys
            .iter()
            .any(|k| dotted == *k || dotted.starts_with(&format!("{k}.")))
        {
            SceneError::new(format!("params.{}", e.field), e.reason)
        } else {
            e
        }
    })
}

/// Replace the value at a dotted path (numeric parts index arrays); creates object members.
fn set_path(doc: &mut Value, path: &str, value: Value) -> Result<(), SceneError> {
    let field = format!("params.{path}");
    let parts: Vec<&str> = path.split('.').collect();
    let mut cur = doc;
    for (k, part) in parts.iter().enumerate() {
        let last = k + 1 == parts.len();
        cur = match cur {
            Value::Object(map) => {
                if last {
                    map.insert((*part).to_string(), value);
                    return Ok(());
                }
                map.entry((*part).to_string())
                    .or_insert_with(|| Value::Object(Default::default()))
            }
            Value::Array(arr) => {
                let i: usize = part
                    .parse()
                    .map_err(|_| SceneError::new(&field, format!("'{part}' is not an index")))?;
                let len = arr.len();
                let slot = arr.get_mut(i).ok_or_else(|| {
                    SceneError::new(&field, format!("index {i} out of range (length {len})"))
                })?;
                if last {
                    *slot = value;
                    return Ok(());
                }
                slot
            }
            _ => {
                return Err(SceneError::new(
                    field,
                    format!("'{part}' does not lead into an object or array"),
                ))
            }
        };
    }
    Ok(())
}

/// Parse `key=value` (value as JSON when it parses, else as a string).
pub fn parse_assignment(text: &str) -> Result<(String, Value), SceneError> {
    let (k, v) = text
        .split_once('=')
        .ok_or_else(|| SceneError::new("--set", format!("'{text}' is not key=value")))?;
    let value = serde_json::from_str(v).unwrap_or_else(|_| Value::String(v.to_string()));
    Ok((k.trim().to_string(), value))
}
