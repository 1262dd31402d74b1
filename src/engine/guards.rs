//! Run guards that need more than one field (issue #7): the energy budget and the particle
//! spacing. The simple guards (non-finite values, a particle leaving the domain, an isolated
//! particle, a linear solver not converging) sit where the step computes the value.
//!
//! Energy. Per unit depth, the kinetic energy of an incompressible flow between fixed walls obeys
//! (viscous dissipation only removes energy)
//!     K(t) <= K(0) + [E_s(0) - E_s(t)] + W_g(t),
//! E_s the surface energy sigma L_lg - sigma cos(theta) L_wet (Young) and
//! W_g = int sum_i m_i g . v_i dt the work of gravity. Since E_s >= -sigma |cos theta| L_wall,
//!     E_s(0) - E_s(t) <= sigma (L_0 + sum_walls |cos theta_w| L_w),
//! L_0 the initial interface length. The guard trips when K exceeds twice that budget (room for
//! the spurious currents a discretisation adds) plus a floor, the energy of every particle moving
//! one spacing over the whole run: a blow-up grows by orders of magnitude in a few steps, so the
//! margin costs only a step or two, and the reason names where the fastest particle is.
//!
//! Spacing. Two particles closer than `COINCIDENT dx` make every least-squares fit through both
//! singular; more than `CLUMPED_FRACTION` of the fluid particles with a neighbour closer than
//! `CLUMP dx` is clumping (the tensile-instability signature); a fluid particle with no neighbour
//! within `HOLE dx` sits at the edge of a hole that particle management did not fill.

use crate::scene::{Boundary, Scene};

use super::domain::{Box2, Vec2};
use super::neighbours::Neighbours;
use super::particles::Particles;

/// Two particles this close (fraction of dx) are one point to a least-squares fit.
pub const COINCIDENT: f64 = 0.02;
/// A nearest neighbour this close (fraction of dx) counts as clumped.
pub const CLUMP: f64 = 0.25;
/// The fraction of fluid particles that may be clumped before the run stops.
pub const CLUMPED_FRACTION: f64 = 0.05;
/// A fluid particle without a neighbour within this distance (fraction of dx) borders a hole.
pub const HOLE: f64 = 2.5;

/// The energy the forces of a scene can supply, and the work gravity has done so far.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EnergyBudget {
    /// Kinetic energy at the start (J/m).
    pub kinetic0: f64,
    /// Surface energy that can be released, sigma (L_0 + sum |cos theta| L_wall) (J/m).
    pub surface: f64,
    /// Work of gravity so far, int sum m g . v dt (J/m).
    pub gravity_work: f64,
    /// Below this the kinetic energy is never a blow-up (J/m).
    pub floor: f64,
}

impl EnergyBudget {
    /// The budget of the state `parts` (neighbour lists `nb` current) of `scene`; `vol` is the
    /// area per fluid particle (m^2), `rho` the density per particle (kg/m^3).
    pub fn new(
        scene: &Scene,
        domain: &Box2,
        parts: &Particles,
        nb: &Neighbours,
        rho: &[f64],
        vol: f64,
        dx: f64,
    ) -> Self {
        let nw = parts.n_wall;
        let kinetic0 = kinetic_energy(parts, rho, vol);
        let surface = match scene.sigma().filter(|_| scene.is_multiphase()) {
            None => 0.0,
            Some(sigma) => {
                // Interface length: particles with a neighbour of another phase within 1.5 dx
                // line both sides of it, about one per dx on each side.
                let reach2 = (1.5 * dx).powi(2);
                let lined = (nw..parts.len())
                    .filter(|&i| {
                        nb.range(i).any(|e| {
                            let j = nb.index[e] as usize;
                            let d = nb.offset[e];
                            j >= nw
                                && parts.phase[j] != parts.phase[i]
                                && d[0] * d[0] + d[1] * d[1] < reach2
                        })
                    })
                    .count();
                let l0 = 0.5 * lined as f64 * dx;
                let ext = domain.extent();
                let b = &scene.boundaries;
                let walls = [
                    (&b.x_min, ext[1]),
                    (&b.x_max, ext[1]),
                    (&b.y_min, ext[0]),
                    (&b.y_max, ext[0]),
                ];
                let adhesion: f64 = walls
                    .iter()
                    .map(|(w, len)| match w {
                        Boundary::Wall {
                            contact_angle_deg: Some(t),
                            ..
                        } => t.to_radians().cos().abs() * len,
                        _ => 0.0,
                    })
                    .sum();
                sigma * (l0 + adhesion)
            }
        };
        let ext = domain.extent();
        let area = ext[0] * ext[1];
        let rho_max = scene.phases.iter().map(|p| p.density).fold(0.0, f64::max);
        let u_floor = dx / scene.time.end.max(f64::MIN_POSITIVE);
        Self {
            kinetic0,
            surface,
            gravity_work: 0.0,
            floor: 0.5 * rho_max * area * u_floor * u_floor,
        }
    }

    /// Add one step's work of gravity, dt sum_i rho_i vol g . v_i.
    pub fn add_gravity_work(&mut self, parts: &Particles, rho: &[f64], vol: f64, g: Vec2, dt: f64) {
        let p: f64 = (parts.n_wall..parts.len())
            .map(|i| rho[i] * (g[0] * parts.v[i][0] + g[1] * parts.v[i][1]))
            .sum();
        self.gravity_work += dt * vol * p;
    }

    /// The largest kinetic energy the guard lets through (J/m).
    pub fn limit(&self) -> f64 {
        2.0 * (self.kinetic0 + self.surface + self.gravity_work).max(0.0) + self.floor
    }
}

/// Kinetic energy per unit depth, sum 0.5 rho_i vol |v_i|^2 over fluid particles (J/m).
pub fn kinetic_energy(parts: &Particles, rho: &[f64], vol: f64) -> f64 {
    (parts.n_wall..parts.len())
        .map(|i| {
            let v = parts.v[i];
            0.5 * rho[i] * vol * (v[0] * v[0] + v[1] * v[1])
        })
        .sum()
}

/// A spacing guard that tripped.
#[derive(Debug, Clone, PartialEq)]
pub struct SpacingFault {
    /// Guard name.
    pub guard: &'static str,
    /// What it saw.
    pub detail: String,
    /// Where (m).
    pub at: Vec2,
}

/// Check the spacing of the fluid particles against `COINCIDENT`, `CLUMP` and `HOLE` (fractions
/// of dx). Particle management (when on) has run first: it fills gaps wider than 2.7 dx.
pub fn check_spacing(parts: &Particles, nb: &Neighbours, dx: f64) -> Option<SpacingFault> {
    let nw = parts.n_wall;
    let nf = parts.n_fluid();
    let (mut clumped, mut closest, mut at) = (0usize, f64::INFINITY, [0.0; 2]);
    let (mut hole_at, mut hole_gap) = (None, 0.0);
    for i in nw..parts.len() {
        let mut nn2 = f64::INFINITY;
        // Fluid neighbours for clumping (walls keep fluid at a quarter spacing by design), all
        // neighbours for holes.
        let mut any2 = f64::INFINITY;
        for e in nb.range(i) {
            let j = nb.index[e] as usize;
            if j == i {
                continue;
            }
            let d = nb.offset[e];
            let d2 = d[0] * d[0] + d[1] * d[1];
            any2 = any2.min(d2);
            if j >= nw {
                nn2 = nn2.min(d2);
            }
        }
        let nn = nn2.sqrt() / dx;
        let gap = any2.sqrt() / dx;
        if nn < closest {
            closest = nn;
            at = parts.x[i];
        }
        if nn < CLUMP {
            clumped += 1;
        }
        if gap > HOLE && gap > hole_gap {
            hole_gap = gap;
            hole_at = Some(parts.x[i]);
        }
    }
    if closest < COINCIDENT {
        return Some(SpacingFault {
            guard: "coincident_particles",
            detail: format!(
                "two particles {closest:.3e} dx apart (below {COINCIDENT} dx): their fits are singular"
            ),
            at,
        });
    }
    if clumped as f64 > CLUMPED_FRACTION * nf as f64 {
        return Some(SpacingFault {
            guard: "clumping",
            detail: format!(
                "{clumped} of {nf} fluid particles have a neighbour closer than {CLUMP} dx (closest {closest:.3} dx)"
            ),
            at,
        });
    }
    hole_at.map(|at| SpacingFault {
        guard: "hole",
        detail: format!(
            "a fluid particle's nearest neighbour is {hole_gap:.2} dx away (above {HOLE} dx)"
        ),
        at,
    })
}
