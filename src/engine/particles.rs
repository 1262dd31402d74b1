//! Particles as structure-of-arrays, and the initial cloud built from a scene.
//!
//! Wall particles come first (indices `0..n_wall`) and never move; fluid particles follow.
//! Walls are one layer of particles on the box sides (METHOD.md 6a), carrying the unit normal
//! that points out of the fluid and their velocity condition.

use crate::scene::{Boundary, InitialVelocity, Scene, Shape, Slip};

use super::domain::{Box2, Vec2};

/// Velocity condition of a wall particle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum WallBc {
    /// v = 0.
    NoSlip = 0,
    /// Normal component zero, tangential component with zero normal derivative.
    FreeSlip = 1,
    /// A corner between two walls: v = 0.
    Corner = 2,
}

impl WallBc {
    /// From the byte stored in checkpoints.
    pub fn from_u8(b: u8) -> Option<Self> {
        match b {
            0 => Some(WallBc::NoSlip),
            1 => Some(WallBc::FreeSlip),
            2 => Some(WallBc::Corner),
            _ => None,
        }
    }
}

/// All particle data.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Particles {
    /// Positions (m).
    pub x: Vec<Vec2>,
    /// Velocities (m/s).
    pub v: Vec<Vec2>,
    /// Pressures (Pa); also the warm start of the next pressure solve.
    pub p: Vec<f64>,
    /// Phase index of each particle (walls: 0, unused).
    pub phase: Vec<u8>,
    /// Carried signed distance to the interface (m), positive inside the non-background phases
    /// (METHOD.md 5b); zero for one-phase scenes. Its sign is the label's at creation.
    pub phi: Vec<f64>,
    /// Number of wall particles (they come first).
    pub n_wall: usize,
    /// Unit normal of each wall particle, pointing out of the fluid into the wall.
    pub wall_normal: Vec<Vec2>,
    /// Velocity condition of each wall particle.
    pub wall_bc: Vec<WallBc>,
}

impl Particles {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Number of fluid particles.
    pub fn n_fluid(&self) -> usize {
        self.x.len() - self.n_wall
    }

    /// True for a wall particle.
    #[inline]
    pub fn is_wall(&self, i: usize) -> bool {
        i < self.n_wall
    }
}

/// Deterministic SplitMix64 generator for the initial jitter (no global state).
pub struct SplitMix(u64);

impl SplitMix {
    /// Seeded generator.
    pub fn new(seed: u64) -> Self {
        Self(seed ^ 0x9E37_79B9_7F4A_7C15)
    }
    /// Uniform in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// True when x lies inside a region shape.
pub fn shape_contains(shape: &Shape, x: Vec2) -> bool {
    match shape {
        Shape::Rectangle { min, max } => {
            x[0] >= min[0] && x[0] <= max[0] && x[1] >= min[1] && x[1] <= max[1]
        }
        Shape::Circle { center, radius } => {
            let d = [x[0] - center[0], x[1] - center[1]];
            d[0] * d[0] + d[1] * d[1] <= radius * radius
        }
        Shape::Ellipse { center, radii } => {
            let d = [(x[0] - center[0]) / radii[0], (x[1] - center[1]) / radii[1]];
            d[0] * d[0] + d[1] * d[1] <= 1.0
        }
        Shape::Wave {
            level,
            amplitude,
            wavelength,
        } => x[1] <= level + amplitude * (std::f64::consts::TAU * x[0] / wavelength).cos(),
    }
}

/// The phase a scene assigns to a point (later regions override earlier ones).
pub fn phase_at(scene: &Scene, x: Vec2) -> u8 {
    let mut ph = 0u8;
    for r in &scene.regions {
        if shape_contains(&r.shape, x) {
            ph = scene.phase_index(&r.phase).unwrap_or(0) as u8;
        }
    }
    ph
}

/// The box of a scene.
pub fn domain_of(scene: &Scene) -> Box2 {
    Box2 {
        min: [scene.domain.min[0], scene.domain.min[1]],
        max: [scene.domain.max[0], scene.domain.max[1]],
        periodic: [
            matches!(scene.boundaries.x_min, Boundary::Periodic),
            matches!(scene.boundaries.y_min, Boundary::Periodic),
        ],
    }
}

/// Lattice spacing actually used per axis (the domain is divided into whole cells).
pub fn lattice_spacing(scene: &Scene) -> Vec2 {
    let d = domain_of(scene);
    let e = d.extent();
    let mut s = [0.0; 2];
    for k in 0..2 {
        let cells = (e[k] / scene.spacing).round().max(1.0);
        s[k] = e[k] / cells;
    }
    s
}

/// Build the initial cloud: a lattice of spacing ~dx, wall particles on wall sides, fluid
/// particles inside (jittered by the scene's `jitter`), phases from the regions, the initial
/// velocity field.
pub fn initial_particles(scene: &Scene) -> Particles {
    let dom = domain_of(scene);
    let ext = dom.extent();
    let sp = lattice_spacing(scene);
    let cells = [
        (ext[0] / sp[0]).round() as usize,
        (ext[1] / sp[1]).round() as usize,
    ];
    let b = &scene.boundaries;
    let slip_of = |bd: &Boundary| match bd {
        Boundary::Wall { slip, .. } => Some(*slip),
        Boundary::Periodic => None,
    };
    let sides = [
        [slip_of(&b.x_min), slip_of(&b.x_max)],
        [slip_of(&b.y_min), slip_of(&b.y_max)],
    ];
    // Lattice coordinates per axis: periodic axes use cell centres, walled axes the nodes
    // (both ends are wall particles).
    let coords: Vec<Vec<(f64, Option<usize>)>> = (0..2)
        .map(|k| {
            if dom.periodic[k] {
                (0..cells[k])
                    .map(|i| (dom.min[k] + (i as f64 + 0.5) * sp[k], None))
                    .collect()
            } else {
                (0..=cells[k])
                    .map(|i| {
                        let side = if i == 0 {
                            Some(0)
                        } else if i == cells[k] {
                            Some(1)
                        } else {
                            None
                        };
                        (dom.min[k] + i as f64 * sp[k], side)
                    })
                    .collect()
            }
        })
        .collect();
    let mut walls = Particles::default();
    let mut fluid_x = Vec::new();
    let mut rng = SplitMix::new(scene.seed);
    let dxm = sp[0].min(sp[1]);
    for &(y, sy) in &coords[1] {
        for &(x, sx) in &coords[0] {
            match (sx, sy) {
                (None, None) => {
                    let mut p = [x, y];
                    if scene.jitter > 0.0 {
                        p[0] += scene.jitter * dxm * (2.0 * rng.next_f64() - 1.0);
                        p[1] += scene.jitter * dxm * (2.0 * rng.next_f64() - 1.0);
                        p = dom.wrap(p);
                    }
                    fluid_x.push(p);
                }
                _ => {
                    let mut n = [0.0, 0.0];
                    let mut bcs = Vec::new();
                    if let Some(s) = sx {
                        n[0] = if s == 0 { -1.0 } else { 1.0 };
                        bcs.push(sides[0][s].unwrap_or(Slip::NoSlip));
                    }
                    if let Some(s) = sy {
                        n[1] = if s == 0 { -1.0 } else { 1.0 };
                        bcs.push(sides[1][s].unwrap_or(Slip::NoSlip));
                    }
                    let bc = if bcs.len() == 2 {
                        let l = std::f64::consts::FRAC_1_SQRT_2;
                        n = [n[0] * l, n[1] * l];
                        WallBc::Corner
                    } else if bcs[0] == Slip::FreeSlip {
                        WallBc::FreeSlip
                    } else {
                        WallBc::NoSlip
                    };
                    walls.x.push([x, y]);
                    walls.wall_normal.push(n);
                    walls.wall_bc.push(bc);
                }
            }
        }
    }
    let n_wall = walls.x.len();
    let mut pts = walls;
    pts.n_wall = n_wall;
    pts.x.extend(fluid_x);
    let n = pts.x.len();
    pts.phase = (0..n)
        .map(|i| {
            if i < n_wall {
                0
            } else {
                phase_at(scene, pts.x[i])
            }
        })
        .collect();
    pts.p = vec![0.0; n];
    pts.phi = if scene.is_multiphase() {
        (0..n)
            .map(|i| signed_distance(scene, &dom, pts.x[i]))
            .collect()
    } else {
        vec![0.0; n]
    };
    pts.v = (0..n)
        .map(|i| {
            if i < n_wall {
                return [0.0, 0.0];
            }
            initial_velocity(scene, &dom, pts.x[i])
        })
        .collect();
    pts
}

/// The scene's initial velocity at x.
pub fn initial_velocity(scene: &Scene, dom: &Box2, x: Vec2) -> Vec2 {
    match &scene.initial_velocity {
        InitialVelocity::Uniform { value } => [value[0], value[1]],
        InitialVelocity::Morris { center, v0, r0 } => {
            let (xs, ys) = (x[0] - center[0], x[1] - center[1]);
            let r = (xs * xs + ys * ys).sqrt();
            if r == 0.0 {
                return [0.0, 0.0];
            }
            let e = (-r / r0).exp();
            [
                v0 * (xs / r0) * (1.0 - ys * ys / (r0 * r)) * e,
                -v0 * (ys / r0) * (1.0 - xs * xs / (r0 * r)) * e,
            ]
        }
        InitialVelocity::TaylorGreen { amplitude } => {
            let k = 2.0 * std::f64::consts::PI / dom.extent()[0];
            let (xs, ys) = (x[0] - dom.min[0], x[1] - dom.min[1]);
            [
                -amplitude * (k * xs).cos() * (k * ys).sin(),
                amplitude * (k * xs).sin() * (k * ys).cos(),
            ]
        }
    }
}

/// Signed distance to the boundary of one shape (positive inside). Rectangle sides that lie on
/// or beyond a wall are moved out of reach: a side along a wall is not an interface.
/// (Distances across a periodic side are not wrapped: shapes are taken inside one period.) The ellipse
/// uses the first-order distance f / |grad f| of f = |(x - c) / r| - 1.
pub fn shape_distance(shape: &Shape, dom: &Box2, x: Vec2) -> f64 {
    match shape {
        Shape::Rectangle { min, max } => {
            let far = 10.0 * (dom.extent()[0] + dom.extent()[1]);
            let mut lo = [min[0], min[1]];
            let mut hi = [max[0], max[1]];
            for k in 0..2 {
                let tol = 1e-12 * dom.extent()[k];
                let (at_lo, at_hi) = (lo[k] <= dom.min[k] + tol, hi[k] >= dom.max[k] - tol);
                // A wall side is not an interface; on a periodic axis a rectangle that spans the
                // whole period has no side at all.
                if dom.periodic[k] {
                    if at_lo && at_hi {
                        lo[k] = dom.min[k] - far;
                        hi[k] = dom.max[k] + far;
                    }
                } else {
                    if at_lo {
                        lo[k] = dom.min[k] - far;
                    }
                    if at_hi {
                        hi[k] = dom.max[k] + far;
                    }
                }
            }
            let d = [
                (lo[0] - x[0]).max(x[0] - hi[0]),
                (lo[1] - x[1]).max(x[1] - hi[1]),
            ];
            let outside = (d[0].max(0.0).powi(2) + d[1].max(0.0).powi(2)).sqrt();
            let inside = d[0].max(d[1]).min(0.0);
            -(outside + inside)
        }
        Shape::Circle { center, radius } => {
            radius - ((x[0] - center[0]).powi(2) + (x[1] - center[1]).powi(2)).sqrt()
        }
        Shape::Wave {
            level,
            amplitude,
            wavelength,
        } => {
            // First-order distance to the curve: (y_c(x) - y) / sqrt(1 + y_c'(x)^2).
            let k = std::f64::consts::TAU / wavelength;
            let yc = level + amplitude * (k * x[0]).cos();
            let slope = -amplitude * k * (k * x[0]).sin();
            (yc - x[1]) / (1.0 + slope * slope).sqrt()
        }
        Shape::Ellipse { center, radii } => {
            let q = [(x[0] - center[0]) / radii[0], (x[1] - center[1]) / radii[1]];
            let r = (q[0] * q[0] + q[1] * q[1]).sqrt();
            if r == 0.0 {
                return radii[0].min(radii[1]);
            }
            let g = [q[0] / (r * radii[0]), q[1] / (r * radii[1])];
            -(r - 1.0) / (g[0] * g[0] + g[1] * g[1]).sqrt()
        }
    }
}

/// Signed distance to the interface of the scene's regions, positive in the non-background
/// phases: regions are combined in order (a non-background region is a union, a background
/// region a subtraction), as the phase labels are.
pub fn signed_distance(scene: &Scene, dom: &Box2, x: Vec2) -> f64 {
    let mut phi = f64::NEG_INFINITY;
    for r in &scene.regions {
        let d = shape_distance(&r.shape, dom, x);
        if scene.phase_index(&r.phase).unwrap_or(0) != 0 {
            phi = phi.max(d);
        } else {
            phi = phi.min(-d);
        }
    }
    if phi.is_finite() {
        phi
    } else {
        -(dom.extent()[0] + dom.extent()[1])
    }
}
