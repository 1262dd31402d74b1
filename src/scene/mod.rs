//! The scene format: what a user submits (JSON), checked field by field before any work.
//!
//! The scene sits between the engine and the service: the engine builds its particles from a
//! validated [`Scene`]; the service stores and streams what a scene asks for. Field names are a
//! contract (see the engine issue); unknown fields are refused so that a typo never silently
//! changes a run.
//!
//! Units: SI by default (m, s, kg/m^3, Pa s, N/m); a non-dimensional scene is fine as long as it is
//! consistent.

pub mod presets;
mod validate;

use serde::{Deserialize, Serialize};

pub use validate::{validate_scene, Limits};

/// A scene error: the JSON path of the offending field (e.g. `regions[2].shape.radius`) and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error, Serialize)]
#[error("{field}: {reason}")]
pub struct SceneError {
    /// Path of the field, in `a.b[3].c` form; `$` for the document itself.
    pub field: String,
    /// Human-readable reason.
    pub reason: String,
}

impl SceneError {
    /// A new error at `field`.
    pub fn new(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            reason: reason.into(),
        }
    }
}

/// A complete simulation scene.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// A label for the run.
    #[serde(default = "default_name")]
    pub name: String,
    /// Spatial dimension; only 2 runs today.
    #[serde(default = "default_dimension")]
    pub dimension: u32,
    /// The box [min, max] (m).
    pub domain: Domain,
    /// What each side of the box is.
    #[serde(default)]
    pub boundaries: Boundaries,
    /// Initial particle spacing dx (m).
    pub spacing: f64,
    /// Neighbour radius h as a multiple of `spacing` (METHOD.md 2: 3.0).
    #[serde(default = "default_smoothing")]
    pub smoothing_factor: f64,
    /// Fluids; `phases[0]` is the background that fills what no region claims.
    pub phases: Vec<Phase>,
    /// Regions applied in order (later ones override).
    #[serde(default)]
    pub regions: Vec<Region>,
    /// Initial velocity field.
    #[serde(default)]
    pub initial_velocity: InitialVelocity,
    /// Gravity vector (m/s^2); absent or zero means no gravity term at all.
    #[serde(default)]
    pub gravity: Option<Vec<f64>>,
    /// Time span and step control.
    pub time: TimeSpec,
    /// What to write and how often.
    #[serde(default)]
    pub output: OutputSpec,
    /// Surface tension coefficient sigma (N/m); absent or zero means no surface force.
    #[serde(default)]
    pub surface_tension: Option<f64>,
    /// The phase whose contact angle walls impose (default `phases[1]`).
    #[serde(default)]
    pub wetting_phase: Option<String>,
    /// Discretisation choices (defaults are the converged ones of METHOD.md).
    #[serde(default)]
    pub scheme: Scheme,
    /// Random displacement of the initial fluid particles, as a fraction of `spacing` (0..0.4).
    #[serde(default)]
    pub jitter: f64,
    /// Seed of the deterministic jitter.
    #[serde(default)]
    pub seed: u64,
    /// A validation case with an exact answer to compare against (carried into the summary).
    #[serde(default)]
    pub case: Option<Case>,
}

fn default_name() -> String {
    "scene".into()
}
fn default_dimension() -> u32 {
    2
}
fn default_smoothing() -> f64 {
    3.0
}

/// The simulation box.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Domain {
    /// Lower corner (m).
    pub min: Vec<f64>,
    /// Upper corner (m).
    pub max: Vec<f64>,
}

/// The sides of the box.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct Boundaries {
    /// Side x = min.
    #[serde(default)]
    pub x_min: Boundary,
    /// Side x = max.
    #[serde(default)]
    pub x_max: Boundary,
    /// Side y = min.
    #[serde(default)]
    pub y_min: Boundary,
    /// Side y = max.
    #[serde(default)]
    pub y_max: Boundary,
}

impl Boundaries {
    /// The sides in the order x_min, x_max, y_min, y_max with their field names.
    pub fn sides(&self) -> [(&'static str, &Boundary); 4] {
        [
            ("x_min", &self.x_min),
            ("x_max", &self.x_max),
            ("y_min", &self.y_min),
            ("y_max", &self.y_max),
        ]
    }
}

/// One side of the box.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Boundary {
    /// A solid wall made of one layer of fixed boundary particles.
    Wall {
        /// Velocity condition.
        #[serde(default)]
        slip: Slip,
        /// Static contact angle (degrees, inside the wetting phase); neutral 90 when absent.
        #[serde(default)]
        contact_angle_deg: Option<f64>,
    },
    /// Periodic with the opposite side (must be periodic too).
    Periodic,
}

impl Default for Boundary {
    fn default() -> Self {
        Boundary::Wall {
            slip: Slip::NoSlip,
            contact_angle_deg: None,
        }
    }
}

impl Boundary {
    /// True for a wall.
    pub fn is_wall(&self) -> bool {
        matches!(self, Boundary::Wall { .. })
    }
}

/// Velocity condition at a wall.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum Slip {
    /// v = 0.
    #[default]
    NoSlip,
    /// v . n = 0 and d(v . t)/dn = 0.
    FreeSlip,
}

/// A fluid.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Phase {
    /// Unique name, referenced by regions.
    pub name: String,
    /// Density rho (kg/m^3).
    pub density: f64,
    /// Dynamic viscosity mu (Pa s); 0 means inviscid (no viscous solve).
    #[serde(default)]
    pub viscosity: f64,
}

/// A region of the domain filled with one phase.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Region {
    /// Name of a phase.
    pub phase: String,
    /// Where.
    pub shape: Shape,
}

/// Region shapes.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Shape {
    /// Axis-aligned box.
    Rectangle {
        /// Lower corner (m).
        min: Vec<f64>,
        /// Upper corner (m).
        max: Vec<f64>,
    },
    /// Disc.
    Circle {
        /// Centre (m).
        center: Vec<f64>,
        /// Radius (m).
        radius: f64,
    },
    /// Axis-aligned ellipse.
    Ellipse {
        /// Centre (m).
        center: Vec<f64>,
        /// Semi-axes (m).
        radii: Vec<f64>,
    },
    /// Everything below the curve y = level + amplitude cos(2 pi x / wavelength) (a perturbed
    /// layer, e.g. for Rayleigh-Taylor).
    Wave {
        /// Mean height of the curve (m).
        level: f64,
        /// Amplitude (m).
        amplitude: f64,
        /// Wavelength (m).
        wavelength: f64,
    },
}

/// Initial velocity.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum InitialVelocity {
    /// The same velocity everywhere (m/s).
    Uniform {
        /// Velocity vector (m/s).
        value: Vec<f64>,
    },
    /// Taylor-Green vortex u = -U cos(k x') sin(k y'), v = U sin(k x') cos(k y') with x' = x - x_min,
    /// k = 2 pi / L_x (the box must be square and periodic).
    TaylorGreen {
        /// Amplitude U (m/s).
        amplitude: f64,
    },
    /// The Morris (2000) start of an oscillating drop: with (x, y) relative to `center` and r the
    /// distance, u = V0 (x/r0)(1 - y^2/(r0 r)) exp(-r/r0), v = -V0 (y/r0)(1 - x^2/(r0 r)) exp(-r/r0).
    Morris {
        /// Centre (m).
        center: Vec<f64>,
        /// V0 (m/s).
        v0: f64,
        /// r0 (m).
        r0: f64,
    },
}

impl Default for InitialVelocity {
    fn default() -> Self {
        InitialVelocity::Uniform {
            value: vec![0.0, 0.0],
        }
    }
}

/// Time span and step control.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TimeSpec {
    /// End time (s).
    pub end: f64,
    /// Motion CFL number C in dt <= C h / max|v| (METHOD.md 7).
    #[serde(default = "default_cfl")]
    pub cfl: f64,
    /// Upper bound on dt (s).
    #[serde(default)]
    pub dt_max: Option<f64>,
}

fn default_cfl() -> f64 {
    0.2
}

/// Output control.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Simulated time between output records (s); default end/100.
    #[serde(default)]
    pub interval: Option<f64>,
    /// Write particle frames at output times.
    #[serde(default = "default_true")]
    pub frames: bool,
}

fn default_true() -> bool {
    true
}

impl Default for OutputSpec {
    fn default() -> Self {
        Self {
            interval: None,
            frames: true,
        }
    }
}

/// Discretisation choices.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scheme {
    /// Pressure equation discretisation.
    #[serde(default)]
    pub pressure: PressureScheme,
    /// Curvature estimator of the surface force.
    #[serde(default)]
    pub curvature: CurvatureScheme,
    /// The colour c~ whose least-squares gradient carries the surface force sigma kappa G c~:
    /// the Shepard mean of the neighbours' phases (default) or each particle's own phase.
    #[serde(default)]
    pub colour: ColourScheme,
    /// Particle management (hole filling and merging) on or off.
    #[serde(default = "default_true")]
    pub particle_management: bool,
    /// Relative tolerance of the linear solves (default 1e-10).
    #[serde(default)]
    pub solver_tolerance: Option<f64>,
    /// Re-initialise phi when max | |grad phi| - 1 | in the band exceeds this (METHOD.md 5b).
    #[serde(default = "default_reinit")]
    pub reinit_threshold: f64,
    /// Fraction beta of a re-initialisation's correction applied: phi <- phi + beta (d - phi),
    /// d the closest-point distance (default 1: phi becomes d). A full correction at once
    /// changes the curvature, hence the restoring force, in one step; in an oscillating drop
    /// each such event injected energy (R/dx 8: 2 events, kinetic-energy peak +50 % over a
    /// period). With `reinit_threshold = 0` and beta = 0.1 the correction is a continuous
    /// relaxation instead (the same drop: -7 %).
    #[serde(default = "default_reinit_relaxation")]
    pub reinit_relaxation: f64,
    /// Check each re-initialisation against the distance to the sampled zero level of phi (the
    /// linear zeros on neighbour pairs of opposite sign): where the closest-point value, or the
    /// carried one it refused, differs from that distance by more than this many spacings, the
    /// sampled distance replaces it. 0, the default, is off. It repairs a phi that a
    /// re-initialisation next to a wall has ratcheted towards zero under a receding 150 deg
    /// line (then read as a drop lifted off the wall); as the default (0.5) it changes other
    /// moving-line results by degrees either way (issue #4 note, session 17). With the check
    /// a closest point farther than h / 2 from every fluid particle is also refused: ahead of a
    /// line spreading to 30 deg the gas keeps stale carried phi whose neighbours' models grow a
    /// false zero along (and inside) the wall that runs into the line; 0.5 with that refusal
    /// keeps a 30 deg spread stable to 20 reference times at R0/dx 10 and 12, where the
    /// unchecked preset breaks up (issue #4 note, session 29).
    #[serde(default)]
    pub reinit_check: f64,
    /// Refuse a re-initialisation's closest point that no fluid particle of the other sign
    /// supports: an interface at distance d from a particle has such particles within d + h of
    /// it. On (the default), a zero that only a one-sided model next to a wall has can no longer
    /// ratchet phi towards zero a quarter at a time: under gravity the gas along the floor went
    /// to phi = 0 within 2 s, seeded false contact points and a Bond 10 puddle spread to 51 /
    /// 66 deg instead of holding 90 (issue #4 note, session 45). Off is the re-initialisation
    /// before session 45, kept for comparison: the extended contact-line scheme reaches 30 deg
    /// only with it off (the collapsing gas phi ahead of the line leads the line on).
    #[serde(default = "default_true")]
    pub reinit_support: bool,
    /// Particle-shifting coefficient C (METHOD.md 5c found 0.5 for a high-density-ratio drop);
    /// 0, the default, leaves the particles Lagrangian. Shifting stabilises clumping clouds but
    /// its first-order field transfer adds dissipation (a Taylor-Green vortex decays 1-4 % too
    /// fast with it).
    #[serde(default = "default_shifting")]
    pub shifting: f64,
    /// Form of the implicit viscous predictor (METHOD.md 3, 4).
    #[serde(default)]
    pub viscous: ViscousForm,
    /// Rate F of the particle-scale velocity filter of the incremental viscous form
    /// (dimensionless, default 0 = off): before each predictor v^n <- v^n - eps (v^n - Q v^n),
    /// Q v the value of the local quadratic least-squares fit of v (the value stencil),
    /// eps = min(1, F dt / t_f), t_f the capillary time at the spacing,
    /// sqrt(rho_mean dx^3 / (2 pi sigma)) (with no surface tension the viscous time
    /// dx^2 / nu_max). The part of v its fit does not represent then decays at a rate of about
    /// F / t_f whatever dt, while a resolved field changes by its O(h^3) misfit. The
    /// incremental form alone
    /// keeps particle-scale noise that the least-squares divergence, gradient and Laplacian do
    /// not see: the oscillating drop at R/dx 24 diverged at 0.8 periods from velocity noise at
    /// its poles (issue #3 note, session 18).
    #[serde(default)]
    pub velocity_filter: f64,
    /// Weight tau of the compact Laplacian in the operator of the velocity part of the
    /// compatible pressure, (1 - tau) D S (1/rho) G + tau lap / rho (dimensionless; 0 turns it
    /// off). The body-force part keeps the compatible operator, so equilibria stay exact; the
    /// velocity part's divergence is left at dt tau (lap - D S G) p_v / rho, which is zero for
    /// quadratic pressures. It lifts the isolated near-null modes of D S G on jittered clouds
    /// that the filtered viscous rows excited (static drop, R/dx 20: growth 1.14 per step).
    /// Default 0 (one solve with the compatible operator); the `static-drop` preset uses 0.01.
    /// Unused by the classic pressure row.
    #[serde(default = "default_pressure_stabilisation")]
    pub pressure_stabilisation: f64,
    /// Where the contact-angle condition on phi is imposed (METHOD.md 6a).
    #[serde(default)]
    pub wetting: WettingScheme,
    /// Half-width, in units of h, of the free-slip zone around a contact line on no-slip walls
    /// (METHOD.md 6a: a no-slip wall pins the line); 0 pins it.
    #[serde(default = "default_contact_line_slip")]
    pub contact_line_slip: f64,
    /// Level set and velocity next to a contact line (METHOD.md 6a; issue #4 note, session 8).
    #[serde(default)]
    pub contact_line: ContactLineScheme,
    /// Contact-line friction coefficient zeta (Pa s) of the force scheme
    /// (`contact_line` = `force`; unused otherwise): the force per unit length of the line
    /// becomes sigma (cos theta_e - cos theta_d) - zeta U_cl, U_cl the mass-weighted mean fluid
    /// velocity along the wall next to the line (the dissipation of the molecular-kinetic
    /// picture, zeta U_cl^2 per unit length). It changes how fast a line moves, not where it
    /// stops (U_cl = 0 at rest). Default 0 (off).
    #[serde(default)]
    pub contact_line_friction: f64,
    /// The force scheme's contact-point fit (`contact_line` = `force`; unused otherwise).
    #[serde(default)]
    pub contact_fit: ContactFit,
}

/// How the force scheme reads the interface next to a contact line (issue #4 note, session 47).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum ContactFit {
    /// `hydrostatic` where gravity acts across the density jump of two phases and the scene
    /// resolves the capillary length (at least `quality::CAPILLARY_LENGTH_SPACINGS` = 4
    /// spacings, the threshold of the `capillary_length_unresolved` warning), `quadratic`
    /// otherwise: without gravity the two are the same fit, and below 4 spacings a Bond-10
    /// puddle did not come to rest with the cubic term (issue #4 note, session 48).
    #[default]
    Auto,
    /// A quadratic through the zero crossings within 2 h of the point, and the level set
    /// extended along its osculating circle.
    Quadratic,
    /// The quadratic plus the cubic term of the hydrostatic curvature gradient
    /// (rho_+ - rho_-) g / sigma (zero without gravity), which a quadratic over 2 h misses where
    /// the capillary length is a few spacings; and the circle's extension only on the point's
    /// side of the bisector of its chord on the wall line (a small circle turns back to the
    /// wall within the gather).
    Hydrostatic,
    /// `hydrostatic`, then the Young-Laplace arc from the contact point (its curvature
    /// following (rho_+ - rho_-) g . x / sigma along it, at any slope) fitted to the crossings
    /// by Gauss-Newton: it reads the exact drops and menisci under gravity within 0.3 deg where
    /// `hydrostatic` is up to 8 deg off on a puddle's edge (issue #4 note, session 48). Not the
    /// default: not yet validated in runs. Without gravity the same as `hydrostatic`.
    HydrostaticArc,
}

/// Treatment of the fluid next to a contact line.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum ContactLineScheme {
    /// phi next to the wall carried and re-initialised as everywhere else; the slip wall
    /// particles around the line take part in the pressure correction.
    #[default]
    Fitted,
    /// Every step, fluid particles in the band whose foot on the contact-angle line through the
    /// nearest contact point lies beyond the wall take the signed distance to that line: the
    /// level set extended through the wall at theta, which a re-initialisation with the
    /// contact-angle boundary condition gives (a Euclidean distance there has level lines that
    /// meet the wall at 90 deg). A contact point is a sign change of the wall phi between
    /// adjacent wall particles with both phases within h / 2 of it. The slip wall particles
    /// around the line keep the viscous step's tangential velocity (no pressure correction:
    /// their one-sided pressure gradient fed a growing wall mode at a receding 150 deg line).
    Extended,
    /// The wall phi a neutral extrapolation of the fluid's (no angle condition), and at each
    /// contact point the unbalanced Young force sigma (cos theta - cos theta_d) along the wall,
    /// theta_d the local angle of a quadratic fitted to the zero crossings next to the point;
    /// the level set there (the fluid where the foot lies beyond the wall, and the wall
    /// particles) taken from the circle osculating the fit, so the curvature next to the line
    /// is the interface's. A circular cap of any angle is an equilibrium of the CSF force with
    /// a neutral wall: the force alone sets the angle, and vanishes when it is reached. The
    /// slip zone as in `extended` (issue #4 note, session 9).
    Force,
}

fn default_contact_line_slip() -> f64 {
    2.0
}

/// Placement of the contact-angle condition m . grad phi = 0 (METHOD.md 6a).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum WettingScheme {
    /// At the contact point of a cubic fit of phi at each wall particle (converges).
    #[default]
    ContactPoint,
    /// At every wall particle near the interface (classical wall adhesion; does not converge
    /// near the contact line for theta != 90).
    WallParticle,
}

/// How the constrained-least-squares viscous rows are applied.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum ViscousForm {
    /// The rows solved for v* itself (classic FPM). The augmented fit is a low-pass filter that
    /// removes the part of v not represented by its local quadratic fit once per step, whatever
    /// dt: a strong stabiliser of the Lagrangian cloud, and a numerical damping whose rate grows
    /// as 1/dt (an oscillating drop runs 15-20 % slow at R/dx = 10).
    #[default]
    Filtered,
    /// The rows solved for dv = v* - v^n, the explicit operator on v^n on the right: consistent
    /// as dt -> 0 (no damping of resolved motion), but the cloud keeps its particle-scale noise.
    Incremental,
}

fn default_reinit() -> f64 {
    0.15
}

fn default_reinit_relaxation() -> f64 {
    1.0
}

fn default_shifting() -> f64 {
    0.0
}

fn default_pressure_stabilisation() -> f64 {
    0.0
}

impl Default for Scheme {
    fn default() -> Self {
        Self {
            pressure: PressureScheme::default(),
            curvature: CurvatureScheme::default(),
            colour: ColourScheme::default(),
            particle_management: true,
            solver_tolerance: None,
            shifting: default_shifting(),
            reinit_threshold: default_reinit(),
            reinit_relaxation: default_reinit_relaxation(),
            reinit_check: 0.0,
            reinit_support: true,
            viscous: ViscousForm::default(),
            velocity_filter: 0.0,
            pressure_stabilisation: default_pressure_stabilisation(),
            wetting: WettingScheme::default(),
            contact_line_slip: default_contact_line_slip(),
            contact_line: ContactLineScheme::default(),
            contact_line_friction: 0.0,
            contact_fit: ContactFit::default(),
        }
    }
}

/// Pressure equation discretisation (METHOD.md 4 step 3).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum PressureScheme {
    /// D (1/rho) G p = D(v*)/dt with the same LS divergence and gradient as the correction.
    #[default]
    Compatible,
    /// The constrained-LS row (1/rho) lap p - (1/rho^2) grad rho . grad p = D(v*)/dt.
    Classic,
}

/// Curvature estimator (METHOD.md 5, 5a, 5b).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum CurvatureScheme {
    /// From the carried signed distance phi (converges on particle clouds).
    #[default]
    LevelSet,
    /// -div n of the smoothed colour (textbook; does not converge on clouds).
    Colour,
}

/// The colour c~ of the surface force F_s = sigma kappa G c~ (METHOD.md 5), 1 in the
/// non-background phases; either choice makes F_s an exact discrete gradient where kappa is
/// constant, so the compatible projection balances it.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum ColourScheme {
    /// The Shepard (kernel-weighted) mean of the fluid neighbours' 0/1 phase: a second
    /// smoothing over h on top of G's, so the force is spread over about 2 h.
    #[default]
    Shepard,
    /// The particle's own 0/1 phase: the force spread over G's reach alone.
    Phase,
}

/// A validation case: the exact answer is computed from the scene's own parameters.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Case {
    /// Fluid at rest under gravity: p = p_top + rho g depth.
    Hydrostatic,
    /// Start-up of plane Poiseuille flow driven by the x-component of `gravity` between walls at
    /// y_min and y_max.
    Poiseuille,
    /// Taylor-Green vortex decaying as exp(-2 nu k^2 t).
    TaylorGreen,
    /// A circular drop at rest (the first circle region): p_in - p_out = sigma / R, v = 0.
    StaticDrop,
    /// A square drop of side a (the first rectangle region) relaxing to a circle of radius
    /// a / sqrt(pi) with p_in - p_out = sigma sqrt(pi) / a.
    SquareDrop,
    /// Linear Rayleigh-Taylor growth of the interface mode of the first wave region:
    /// s^2 = A g k - sigma k^3 / (rho_h + rho_l) (a stable mode when s^2 < 0).
    RayleighTaylor,
    /// A drop (the first circle region, clipped by the wall it crosses) relaxing on that wall to
    /// the cap of its contact angle: R = sqrt(A / (theta - sin theta cos theta)),
    /// w = 2 R sin theta, H = R (1 - cos theta); with gravity towards the wall, the
    /// Young-Laplace shape of the same area (CASES.md).
    SessileDrop,
    /// Liquid filling the lower part of the box (the first rectangle region) between two walls
    /// with the same angle: meniscus depth d = W (1 - sin theta) / (2 cos theta), jump
    /// 2 sigma cos theta / W (CASES.md, no gravity).
    Container,
    /// Mode-2 oscillation of a drop of radius R (the first circle or ellipse region, mean
    /// radius): omega^2 = 6 sigma / (R^3 (rho_i + rho_o)).
    OscillatingDrop,
}

impl Scene {
    /// The four sides in the order x_min, x_max, y_min, y_max (the engine's side numbers).
    pub fn sides(&self) -> [&Boundary; 4] {
        let b = &self.boundaries;
        [&b.x_min, &b.x_max, &b.y_min, &b.y_max]
    }

    /// The static contact angle of side `side` (degrees, inside the wetting phase); 90 for a
    /// neutral wall or a periodic side.
    pub fn contact_angle_deg(&self, side: usize) -> f64 {
        match self.sides()[side] {
            Boundary::Wall {
                contact_angle_deg: Some(t),
                ..
            } => *t,
            _ => 90.0,
        }
    }

    /// True when the wetting phase is the background phase `phases[0]` (the side where the
    /// carried phi is negative), so angles seen from the other phases are 180 - theta.
    pub fn background_wets(&self) -> bool {
        self.wetting_phase
            .as_ref()
            .and_then(|w| self.phases.iter().position(|p| &p.name == w))
            == Some(0)
    }

    /// Parse JSON text into a scene; errors name the JSON path of the bad field.
    pub fn from_json(text: &str) -> Result<Scene, SceneError> {
        let de = &mut serde_json::Deserializer::from_str(text);
        // Deep nesting is refused by serde_json's recursion limit (128) with an error, not a crash.
        serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            let field = if path.is_empty() || path == "." {
                "$".to_string()
            } else {
                path
            };
            SceneError::new(field, e.into_inner().to_string())
        })
    }

    /// Parse an already decoded JSON value.
    pub fn from_value(value: serde_json::Value) -> Result<Scene, SceneError> {
        let text = value.to_string();
        Scene::from_json(&text)
    }

    /// Neighbour radius h = smoothing_factor * spacing (m).
    pub fn smoothing_length(&self) -> f64 {
        self.smoothing_factor * self.spacing
    }

    /// Gravity vector if it is present and non-zero.
    pub fn gravity_vector(&self) -> Option<[f64; 2]> {
        let g = self.gravity.as_ref()?;
        let gv = [
            g.first().copied().unwrap_or(0.0),
            g.get(1).copied().unwrap_or(0.0),
        ];
        if gv[0] == 0.0 && gv[1] == 0.0 {
            None
        } else {
            Some(gv)
        }
    }

    /// Surface tension if present and non-zero.
    pub fn sigma(&self) -> Option<f64> {
        self.surface_tension.filter(|s| *s != 0.0)
    }

    /// The hydrostatic curvature gradient of phase `k` against `phases[0]`,
    /// G_k = (rho_k - rho_0) g / sigma (1/m^2; METHOD.md section 6): at rest the interface
    /// curvature changes along it as d kappa = G_k . dx, and |G_k|^(-1/2) is the capillary
    /// length. None without gravity or surface tension, or when `k` names no phase.
    pub fn capillary_gradient(&self, k: usize) -> Option<[f64; 2]> {
        let g = self.gravity_vector()?;
        let sigma = self.sigma()?;
        let scale = (self.phases.get(k)?.density - self.phases.first()?.density) / sigma;
        Some([scale * g[0], scale * g[1]])
    }

    /// Output interval (s).
    pub fn output_interval(&self) -> f64 {
        self.output.interval.unwrap_or(self.time.end / 100.0)
    }

    /// Index of a phase by name.
    pub fn phase_index(&self, name: &str) -> Option<usize> {
        self.phases.iter().position(|p| p.name == name)
    }

    /// True when some particle of a phase other than `phases[0]` can exist.
    pub fn is_multiphase(&self) -> bool {
        self.phases.len() > 1
            && self
                .regions
                .iter()
                .any(|r| self.phase_index(&r.phase).unwrap_or(0) != 0)
    }

    /// True when any side is a wall.
    pub fn has_walls(&self) -> bool {
        self.boundaries.sides().iter().any(|(_, b)| b.is_wall())
    }
}
