//! Semantic checks of a parsed scene. Every error names the field path and the reason.

use super::{Boundary, Case, InitialVelocity, Scene, SceneError, Shape, ViscousForm};

/// Limits configured by the caller (the CLI or the service).
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    /// Largest particle count a scene may create.
    pub max_particles: usize,
    /// Largest number of output records.
    pub max_outputs: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_particles: 2_000_000,
            max_outputs: 100_000,
        }
    }
}

type R = Result<(), SceneError>;

fn err(field: impl Into<String>, reason: impl Into<String>) -> R {
    Err(SceneError::new(field, reason))
}

fn finite(field: &str, v: f64) -> R {
    if v.is_finite() {
        Ok(())
    } else {
        err(field, format!("must be a finite number, got {v}"))
    }
}

fn positive(field: &str, v: f64) -> R {
    finite(field, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        err(field, format!("must be positive, got {v}"))
    }
}

fn vector(field: &str, v: &[f64], dim: usize) -> R {
    if v.len() != dim {
        return err(
            field,
            format!(
                "must have {dim} components (the scene's dimension), got {}",
                v.len()
            ),
        );
    }
    for (k, x) in v.iter().enumerate() {
        finite(&format!("{field}[{k}]"), *x)?;
    }
    Ok(())
}

/// Number of lattice points along one axis of length `len` with spacing `dx`.
pub(crate) fn axis_count(len: f64, dx: f64, periodic: bool) -> usize {
    let cells = (len / dx).round().max(1.0) as usize;
    if periodic {
        cells
    } else {
        cells + 1
    }
}

/// Check a scene against the format's rules and the caller's limits.
pub fn validate_scene(s: &Scene, limits: &Limits) -> R {
    if s.dimension != 2 {
        return err(
            "dimension",
            format!("only dimension 2 is supported today, got {}", s.dimension),
        );
    }
    let dim = 2usize;
    vector("domain.min", &s.domain.min, dim)?;
    vector("domain.max", &s.domain.max, dim)?;
    for k in 0..dim {
        if s.domain.max[k] <= s.domain.min[k] {
            return err(
                format!("domain.max[{k}]"),
                format!(
                    "must be greater than domain.min[{k}] ({} <= {})",
                    s.domain.max[k], s.domain.min[k]
                ),
            );
        }
    }
    let b = &s.boundaries;
    for (axis, lo, hi, lo_name, hi_name) in [
        (0, &b.x_min, &b.x_max, "x_min", "x_max"),
        (1, &b.y_min, &b.y_max, "y_min", "y_max"),
    ] {
        let _ = axis;
        match (lo, hi) {
            (Boundary::Periodic, Boundary::Periodic) => {}
            (Boundary::Periodic, _) => {
                return err(
                    format!("boundaries.{hi_name}"),
                    format!("must be periodic because boundaries.{lo_name} is periodic"),
                )
            }
            (_, Boundary::Periodic) => {
                return err(
                    format!("boundaries.{lo_name}"),
                    format!("must be periodic because boundaries.{hi_name} is periodic"),
                )
            }
            _ => {}
        }
    }
    for (name, side) in b.sides() {
        if let Boundary::Wall {
            contact_angle_deg: Some(theta),
            ..
        } = side
        {
            let f = format!("boundaries.{name}.contact_angle_deg");
            finite(&f, *theta)?;
            if *theta <= 0.0 || *theta >= 180.0 {
                return err(
                    f,
                    format!("must lie strictly between 0 and 180 degrees, got {theta}"),
                );
            }
        }
    }
    positive("spacing", s.spacing)?;
    let ext = [
        s.domain.max[0] - s.domain.min[0],
        s.domain.max[1] - s.domain.min[1],
    ];
    let min_ext = ext[0].min(ext[1]);
    if s.spacing > min_ext {
        return err(
            "spacing",
            format!(
                "is larger than the domain ({} > smallest extent {min_ext})",
                s.spacing
            ),
        );
    }
    if s.spacing * 4.0 > min_ext {
        return err(
            "spacing",
            format!("leaves fewer than 4 particles across the domain (extent {min_ext})"),
        );
    }
    finite("smoothing_factor", s.smoothing_factor)?;
    if !(2.0..=4.0).contains(&s.smoothing_factor) {
        return err(
            "smoothing_factor",
            format!(
                "must be between 2 and 4 (METHOD.md 2 recommends 3), got {}",
                s.smoothing_factor
            ),
        );
    }
    let h = s.smoothing_length();
    let periodic = [
        matches!(b.x_min, Boundary::Periodic),
        matches!(b.y_min, Boundary::Periodic),
    ];
    for k in 0..dim {
        if periodic[k] && ext[k] < 3.0 * h {
            return err(
                format!("domain.max[{k}]"),
                format!(
                    "a periodic extent must be at least 3 neighbour radii (3 h = {}), got {}",
                    3.0 * h,
                    ext[k]
                ),
            );
        }
    }
    // Particle count before anything is allocated.
    let count = axis_count(ext[0], s.spacing, periodic[0]) as f64
        * axis_count(ext[1], s.spacing, periodic[1]) as f64;
    if count > limits.max_particles as f64 {
        return err(
            "spacing",
            format!(
                "gives {count:.0} particles, over the configured maximum of {}",
                limits.max_particles
            ),
        );
    }
    if s.phases.is_empty() {
        return err("phases", "at least one phase is required");
    }
    if s.phases.len() > 16 {
        return err("phases", "at most 16 phases are supported");
    }
    for (i, p) in s.phases.iter().enumerate() {
        if p.name.trim().is_empty() {
            return err(format!("phases[{i}].name"), "must not be empty");
        }
        if s.phases[..i].iter().any(|q| q.name == p.name) {
            return err(
                format!("phases[{i}].name"),
                format!("duplicate phase name '{}'", p.name),
            );
        }
        positive(&format!("phases[{i}].density"), p.density)?;
        let f = format!("phases[{i}].viscosity");
        finite(&f, p.viscosity)?;
        if p.viscosity < 0.0 {
            return err(f, format!("must not be negative, got {}", p.viscosity));
        }
    }
    for (i, r) in s.regions.iter().enumerate() {
        if s.phase_index(&r.phase).is_none() {
            return err(
                format!("regions[{i}].phase"),
                format!("no phase named '{}'", r.phase),
            );
        }
        let base = format!("regions[{i}].shape");
        let (lo, hi) = match &r.shape {
            Shape::Rectangle { min, max } => {
                vector(&format!("{base}.min"), min, dim)?;
                vector(&format!("{base}.max"), max, dim)?;
                for k in 0..dim {
                    if max[k] <= min[k] {
                        return err(
                            format!("{base}.max[{k}]"),
                            format!("must be greater than {base}.min[{k}]"),
                        );
                    }
                }
                ([min[0], min[1]], [max[0], max[1]])
            }
            Shape::Circle { center, radius } => {
                vector(&format!("{base}.center"), center, dim)?;
                positive(&format!("{base}.radius"), *radius)?;
                (
                    [center[0] - radius, center[1] - radius],
                    [center[0] + radius, center[1] + radius],
                )
            }
            Shape::Wave {
                level,
                amplitude,
                wavelength,
            } => {
                finite(&format!("{base}.level"), *level)?;
                finite(&format!("{base}.amplitude"), *amplitude)?;
                positive(&format!("{base}.wavelength"), *wavelength)?;
                (
                    [s.domain.min[0], s.domain.min[1] - 1.0],
                    [s.domain.max[0], level + amplitude.abs()],
                )
            }
            Shape::Ellipse { center, radii } => {
                vector(&format!("{base}.center"), center, dim)?;
                vector(&format!("{base}.radii"), radii, dim)?;
                for k in 0..dim {
                    positive(&format!("{base}.radii[{k}]"), radii[k])?;
                }
                (
                    [center[0] - radii[0], center[1] - radii[1]],
                    [center[0] + radii[0], center[1] + radii[1]],
                )
            }
        };
        for k in 0..dim {
            if hi[k] <= s.domain.min[k] || lo[k] >= s.domain.max[k] {
                return err(base, "lies wholly outside the domain");
            }
        }
    }
    match &s.initial_velocity {
        InitialVelocity::Uniform { value } => vector("initial_velocity.value", value, dim)?,
        InitialVelocity::Morris { .. } => {}
        InitialVelocity::TaylorGreen { amplitude } => {
            finite("initial_velocity.amplitude", *amplitude)?;
            if !(periodic[0] && periodic[1]) {
                return err(
                    "initial_velocity",
                    "taylor_green needs periodic boundaries on all sides",
                );
            }
            if ((ext[0] - ext[1]) / ext[0]).abs() > 1e-9 {
                return err("initial_velocity", "taylor_green needs a square domain");
            }
        }
    }
    if let InitialVelocity::Morris { center, v0, r0 } = &s.initial_velocity {
        vector("initial_velocity.center", center, dim)?;
        finite("initial_velocity.v0", *v0)?;
        positive("initial_velocity.r0", *r0)?;
    }
    if let Some(g) = &s.gravity {
        vector("gravity", g, dim)?;
    }
    positive("time.end", s.time.end)?;
    finite("time.cfl", s.time.cfl)?;
    if s.time.cfl <= 0.0 || s.time.cfl > 1.0 {
        return err("time.cfl", format!("must be in (0, 1], got {}", s.time.cfl));
    }
    if let Some(d) = s.time.dt_max {
        positive("time.dt_max", d)?;
    }
    if let Some(iv) = s.output.interval {
        positive("output.interval", iv)?;
    }
    let outputs = s.time.end / s.output_interval();
    if outputs > limits.max_outputs as f64 {
        return err(
            "output.interval",
            format!(
                "gives {outputs:.0} output records, over the maximum of {}",
                limits.max_outputs
            ),
        );
    }
    if let Some(sig) = s.surface_tension {
        finite("surface_tension", sig)?;
        if sig < 0.0 {
            return err(
                "surface_tension",
                format!("must not be negative, got {sig}"),
            );
        }
    }
    if let Some(w) = &s.wetting_phase {
        if s.phase_index(w).is_none() {
            return err("wetting_phase", format!("no phase named '{w}'"));
        }
    }
    finite("jitter", s.jitter)?;
    if !(0.0..=0.4).contains(&s.jitter) {
        return err(
            "jitter",
            format!(
                "must be between 0 and 0.4 (a fraction of spacing), got {}",
                s.jitter
            ),
        );
    }
    {
        let w = s.scheme.contact_line_slip;
        if !w.is_finite() || !(0.0..=10.0).contains(&w) {
            return err(
                "scheme.contact_line_slip",
                format!("must be in [0, 10] (units of h), got {w}"),
            );
        }
    }
    {
        let z = s.scheme.contact_line_friction;
        if !z.is_finite() || !(0.0..=1e6).contains(&z) {
            return err(
                "scheme.contact_line_friction",
                format!("must be in [0, 1e6] Pa s, got {z}"),
            );
        }
        // The friction acts on the force scheme's line force; elsewhere it would do nothing.
        if z > 0.0 && s.scheme.contact_line != crate::scene::ContactLineScheme::Force {
            return err(
                "scheme.contact_line_friction",
                "acts only with scheme.contact_line \"force\" (the line force it slows)",
            );
        }
    }
    if let Some(tol) = s.scheme.solver_tolerance {
        positive("scheme.solver_tolerance", tol)?;
        if tol > 1e-3 {
            return err(
                "scheme.solver_tolerance",
                format!("must be at most 1e-3, got {tol}"),
            );
        }
    }
    {
        let t = s.scheme.reinit_threshold;
        if !t.is_finite() || t < 0.0 {
            return err(
                "scheme.reinit_threshold",
                format!("must be a finite number >= 0 (0: every step), got {t}"),
            );
        }
        let c = s.scheme.reinit_check;
        if !c.is_finite() || !(0.0..=10.0).contains(&c) {
            return err(
                "scheme.reinit_check",
                format!("must be a finite number in [0, 10] (spacings; 0: off), got {c}"),
            );
        }
        let b = s.scheme.reinit_relaxation;
        if !b.is_finite() || b <= 0.0 || b > 1.0 {
            return err(
                "scheme.reinit_relaxation",
                format!("must be in (0, 1] (the fraction of the correction applied), got {b}"),
            );
        }
    }
    {
        let t = s.scheme.pressure_stabilisation;
        if !t.is_finite() || !(0.0..=0.5).contains(&t) {
            return err(
                "scheme.pressure_stabilisation",
                format!("must be a finite number in [0, 0.5] (the weight of the compact Laplacian), got {t}"),
            );
        }
    }
    {
        let f = s.scheme.velocity_filter;
        if !f.is_finite() || !(0.0..=10.0).contains(&f) {
            return err(
                "scheme.velocity_filter",
                format!("must be a finite number in [0, 10] (a rate per capillary time), got {f}"),
            );
        }
        if f > 0.0 && s.scheme.viscous != ViscousForm::Incremental {
            return err(
                "scheme.velocity_filter",
                "applies to the incremental viscous form only (the filtered form filters all of v every step); set scheme.viscous to \"incremental\" or the filter to 0",
            );
        }
        if f > 0.0 && !s.phases.iter().any(|p| p.viscosity > 0.0) {
            return err(
                "scheme.velocity_filter",
                "acts before the viscous predictor, and no phase has a viscosity (there is none); give a phase a viscosity or set the filter to 0",
            );
        }
    }
    finite("scheme.shifting", s.scheme.shifting)?;
    if !(0.0..=2.0).contains(&s.scheme.shifting) {
        return err(
            "scheme.shifting",
            format!(
                "must be between 0 and 2 (METHOD.md 5c: 0.5), got {}",
                s.scheme.shifting
            ),
        );
    }
    if let Some(case) = &s.case {
        match case {
            Case::Hydrostatic => {
                if s.gravity_vector().is_none() {
                    return err("case", "hydrostatic needs a non-zero gravity");
                }
                if s.sigma().is_some() {
                    return err("case", "hydrostatic has no surface tension");
                }
            }
            Case::Poiseuille => {
                if !periodic[0] || !b.y_min.is_wall() || !b.y_max.is_wall() {
                    return err(
                        "case",
                        "poiseuille needs periodic x sides and walls at y_min and y_max",
                    );
                }
                let g = s.gravity_vector().unwrap_or([0.0, 0.0]);
                if g[0] == 0.0 || g[1] != 0.0 {
                    return err(
                        "case",
                        "poiseuille is driven by gravity along x only (gravity = [g, 0])",
                    );
                }
                if s.phases.len() != 1 || s.phases[0].viscosity <= 0.0 {
                    return err("case", "poiseuille needs one viscous phase");
                }
            }
            Case::RayleighTaylor => {
                if !s
                    .regions
                    .iter()
                    .any(|r| matches!(r.shape, Shape::Wave { .. }))
                {
                    return err("case", "rayleigh_taylor needs a region of shape wave");
                }
                if s.gravity_vector().map(|g| g[1] < 0.0 && g[0] == 0.0) != Some(true) {
                    return err("case", "rayleigh_taylor needs gravity along -y");
                }
            }
            Case::SessileDrop => {
                if !s
                    .regions
                    .iter()
                    .any(|r| matches!(r.shape, Shape::Circle { .. }))
                {
                    return err("case", "sessile_drop needs a region of shape circle");
                }
                if !s.is_multiphase() || s.sigma().is_none() {
                    return err("case", "sessile_drop needs two phases and surface_tension");
                }
            }
            Case::Container => {
                if !s
                    .regions
                    .iter()
                    .any(|r| matches!(r.shape, Shape::Rectangle { .. }))
                {
                    return err("case", "container needs a region of shape rectangle");
                }
                if !s.is_multiphase() || s.sigma().is_none() {
                    return err("case", "container needs two phases and surface_tension");
                }
                if !(s.boundaries.x_min.is_wall() && s.boundaries.x_max.is_wall()) {
                    return err("case", "container needs walls at x_min and x_max");
                }
            }
            Case::StaticDrop | Case::SquareDrop | Case::OscillatingDrop => {
                if !s.is_multiphase() {
                    return err("case", "a drop case needs a second phase in a region");
                }
                let ok = s.regions.iter().any(|r| {
                    matches!(
                        (&r.shape, case),
                        (Shape::Circle { .. }, Case::StaticDrop)
                            | (Shape::Rectangle { .. }, Case::SquareDrop)
                            | (
                                Shape::Circle { .. } | Shape::Ellipse { .. },
                                Case::OscillatingDrop
                            )
                    )
                });
                if !ok {
                    return err("case", "the case's drop shape (circle, rectangle or ellipse) is not among the regions");
                }
            }
            Case::TaylorGreen => {
                if !matches!(s.initial_velocity, InitialVelocity::TaylorGreen { .. }) {
                    return err(
                        "case",
                        "taylor_green needs initial_velocity of type taylor_green",
                    );
                }
                if s.phases.len() != 1 {
                    return err("case", "taylor_green needs one phase");
                }
            }
        }
    }
    Ok(())
}
