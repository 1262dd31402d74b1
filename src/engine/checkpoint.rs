//! The whole simulation state as bytes, and back. A restored run continues exactly as the
//! uninterrupted one: the state includes the warm starts and the matrices the pressure
//! preconditioner was factored from (its factorisation is rebuilt bit for bit on restore).
//!
//! Layout: magic `MNSCKPT6`, then little-endian fields in a fixed order; the scene as JSON.
//! `MNSCKPT5` (the same without the warnings tracker at the end, which then starts afresh) and
//! `MNSCKPT4` (also without the LU precision, which was then always double) are still read.

use crate::scene::Scene;

use super::linear_solver::{Precision, SolveStats};
use super::management::ManagementStats;
use super::particles::{Particles, WallBc};
use super::pressure::projection::SavedSolver;
use super::simulation::{StepInfo, Totals};
use super::sparse::Csr;
use super::timestep::DtLimit;
use super::{EngineError, Simulation};

const MAGIC: &[u8; 8] = b"MNSCKPT6";
/// The previous layout (no warnings tracker), still read.
const MAGIC_V5: &[u8; 8] = b"MNSCKPT5";
/// The layout before (no LU precision: its nested-dissection LUs were double), still read.
const MAGIC_V4: &[u8; 8] = b"MNSCKPT4";

struct W(Vec<u8>);

impl W {
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn bytes(&mut self, b: &[u8]) {
        self.u64(b.len() as u64);
        self.0.extend_from_slice(b);
    }
    fn f64s(&mut self, v: impl ExactSizeIterator<Item = f64>) {
        self.u64(v.len() as u64);
        for x in v {
            self.f64(x);
        }
    }
}

struct Rd<'a>(&'a [u8]);

impl<'a> Rd<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], EngineError> {
        if self.0.len() < n {
            return Err(EngineError::Checkpoint("truncated".into()));
        }
        let (a, b) = self.0.split_at(n);
        self.0 = b;
        Ok(a)
    }
    fn u64(&mut self) -> Result<u64, EngineError> {
        let b = self.take(8)?;
        Ok(u64::from_le_bytes(b.try_into().expect("8 bytes")))
    }
    fn f64(&mut self) -> Result<f64, EngineError> {
        Ok(f64::from_bits(self.u64()?))
    }
    fn len(&mut self, elem: usize) -> Result<usize, EngineError> {
        let n = self.u64()? as usize;
        if n.saturating_mul(elem) > self.0.len() {
            return Err(EngineError::Checkpoint("length past the end".into()));
        }
        Ok(n)
    }
    fn bytes(&mut self) -> Result<&'a [u8], EngineError> {
        let n = self.len(1)?;
        self.take(n)
    }
    fn f64s(&mut self) -> Result<Vec<f64>, EngineError> {
        let n = self.len(8)?;
        (0..n).map(|_| self.f64()).collect()
    }
}

fn stats(w: &mut W, s: &SolveStats) {
    w.u64(s.iterations as u64);
    w.f64(s.residual);
    w.u64(s.refactored as u64);
}

fn read_stats(r: &mut Rd<'_>) -> Result<SolveStats, EngineError> {
    Ok(SolveStats {
        iterations: r.u64()? as usize,
        residual: r.f64()?,
        refactored: r.u64()? != 0,
    })
}

/// Serialise the state.
pub fn save(sim: &Simulation) -> Vec<u8> {
    let mut w = W(Vec::with_capacity(64 + sim.parts.len() * 48));
    w.0.extend_from_slice(MAGIC);
    let scene = serde_json::to_vec(sim.scene()).expect("a scene serialises");
    w.bytes(&scene);
    w.f64(sim.time);
    w.u64(sim.step);
    w.u64(sim.next_output);
    let p = &sim.parts;
    w.u64(p.n_wall as u64);
    w.f64s(
        p.x.iter()
            .flat_map(|x| [x[0], x[1]])
            .collect::<Vec<_>>()
            .into_iter(),
    );
    w.f64s(
        p.v.iter()
            .flat_map(|x| [x[0], x[1]])
            .collect::<Vec<_>>()
            .into_iter(),
    );
    w.f64s(p.p.iter().copied());
    w.bytes(&p.phase);
    w.f64s(p.phi.iter().copied());
    w.f64s(
        p.wall_normal
            .iter()
            .flat_map(|x| [x[0], x[1]])
            .collect::<Vec<_>>()
            .into_iter(),
    );
    w.bytes(&p.wall_bc.iter().map(|b| *b as u8).collect::<Vec<_>>());
    let l = &sim.last;
    w.f64(l.dt);
    w.u64(l.limiter.code() as u64);
    stats(&mut w, &l.pressure);
    stats(&mut w, &l.viscous[0]);
    stats(&mut w, &l.viscous[1]);
    w.f64(l.divergence_rms);
    w.f64(l.divergence_max_dt);
    w.f64(l.gauge_lambda);
    w.u64(l.managed.filled as u64);
    w.u64(l.managed.merged as u64);
    w.u64(l.fallbacks as u64);
    w.u64(l.projection_retries as u64);
    let t = &sim.totals;
    for v in [
        t.pressure_iterations,
        t.viscous_iterations,
        t.pressure_iterations_max,
        t.filled,
        t.merged,
        t.reinitialisations,
        t.reinitialised,
        t.projection_retries,
    ] {
        w.u64(v);
    }
    w.f64s(
        sim.history
            .iter()
            .flat_map(|h| [h[0], h[1]])
            .collect::<Vec<_>>()
            .into_iter(),
    );
    for state in sim.solver_state() {
        w.u64(state.factorisations as u64);
        match state.factored {
            Some(m) => {
                w.u64(1);
                w.u64(m.n as u64);
                w.f64s(m.row_ptr.iter().map(|&x| x as f64));
                w.f64s(m.col.iter().map(|&x| x as f64));
                w.f64s(m.val.iter().copied());
            }
            None => w.u64(0),
        }
        match state.order {
            Some(o) => {
                w.u64(1);
                w.f64s(o.iter().map(|&x| x as f64));
            }
            None => w.u64(0),
        }
        w.u64(match state.precision {
            Precision::Double => 0,
            Precision::Single => 1,
        });
    }
    // The warnings tracker (engine::quality): the start's areas, the walls touched, and what
    // was seen.
    let q = &sim.quality;
    w.f64(q.initial_area.unwrap_or(f64::NAN));
    w.f64(q.initial_contour.unwrap_or(f64::NAN));
    // Bits 0-3 the walls touched, 4-7 those touched at the first record and bit 8 set when that
    // is known (a checkpoint written before it was kept reads as unknown: the next record sets it).
    let bits = |w: &[bool; 4], shift: usize| -> u64 {
        w.iter()
            .enumerate()
            .map(|(k, &t)| (t as u64) << (k + shift))
            .sum()
    };
    w.u64(
        bits(&q.touched, 0)
            + q.initial_walls
                .map_or(0, |walls| bits(&walls, 4) + (1 << 8)),
    );
    w.u64(q.seen.len() as u64);
    for x in &q.seen {
        w.bytes(x.code.as_str().as_bytes());
        w.bytes(x.message.as_bytes());
        w.f64(x.time);
        w.bytes(x.side.as_deref().unwrap_or("").as_bytes());
    }
    w.0
}

fn pairs(v: Vec<f64>) -> Vec<[f64; 2]> {
    v.chunks_exact(2).map(|c| [c[0], c[1]]).collect()
}

/// Restore a state saved by [`save`], validating its scene against the default limits.
pub fn restore(bytes: &[u8]) -> Result<Simulation, EngineError> {
    restore_with_limits(bytes, &crate::scene::Limits::default())
}

/// Restore a state saved by [`save`], validating its scene against `limits`.
pub fn restore_with_limits(
    bytes: &[u8],
    limits: &crate::scene::Limits,
) -> Result<Simulation, EngineError> {
    let mut r = Rd(bytes);
    let (v4, v5) = match r.take(8)? {
        m if m == MAGIC => (false, false),
        m if m == MAGIC_V5 => (false, true),
        m if m == MAGIC_V4 => (true, true),
        _ => return Err(EngineError::Checkpoint("not a meniscus checkpoint".into())),
    };
    let scene: Scene = serde_json::from_slice(r.bytes()?)
        .map_err(|e| EngineError::Checkpoint(format!("scene: {e}")))?;
    crate::scene::validate_scene(&scene, limits)?;
    let time = r.f64()?;
    let step = r.u64()?;
    let next_output = r.u64()?;
    let n_wall = r.u64()? as usize;
    let x = pairs(r.f64s()?);
    let v = pairs(r.f64s()?);
    let p = r.f64s()?;
    let phase = r.bytes()?.to_vec();
    let phi = r.f64s()?;
    let wall_normal = pairs(r.f64s()?);
    let wall_bc = r
        .bytes()?
        .iter()
        .map(|b| {
            WallBc::from_u8(*b).ok_or_else(|| EngineError::Checkpoint("wall condition".into()))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let n = x.len();
    if v.len() != n
        || p.len() != n
        || phase.len() != n
        || phi.len() != n
        || wall_normal.len() != n_wall
        || wall_bc.len() != n_wall
        || n_wall > n
    {
        return Err(EngineError::Checkpoint(
            "inconsistent particle arrays".into(),
        ));
    }
    if phase.iter().any(|&ph| ph as usize >= scene.phases.len()) {
        return Err(EngineError::Checkpoint("phase index out of range".into()));
    }
    let parts = Particles {
        x,
        v,
        p,
        phase,
        phi,
        n_wall,
        wall_normal,
        wall_bc,
    };
    let mut sim = Simulation::with_particles(&scene, parts);
    sim.time = time;
    sim.step = step;
    sim.next_output = next_output;
    let dt = r.f64()?;
    let limiter = match r.u64()? {
        0 => DtLimit::Cfl,
        1 => DtLimit::Gravity,
        2 => DtLimit::DtMax,
        4 => DtLimit::Capillary,
        _ => DtLimit::Output,
    };
    let pressure = read_stats(&mut r)?;
    let v0 = read_stats(&mut r)?;
    let v1 = read_stats(&mut r)?;
    sim.last = StepInfo {
        dt,
        limiter,
        pressure,
        viscous: [v0, v1],
        divergence_rms: r.f64()?,
        divergence_max_dt: r.f64()?,
        gauge_lambda: r.f64()?,
        managed: ManagementStats {
            filled: r.u64()? as usize,
            merged: r.u64()? as usize,
        },
        fallbacks: r.u64()? as usize,
        projection_retries: r.u64()? as usize,
        walls: Default::default(),
    };
    sim.totals = Totals {
        pressure_iterations: r.u64()?,
        viscous_iterations: r.u64()?,
        pressure_iterations_max: r.u64()?,
        filled: r.u64()?,
        merged: r.u64()?,
        reinitialisations: r.u64()?,
        reinitialised: r.u64()?,
        projection_retries: r.u64()?,
    };
    sim.history = pairs(r.f64s()?);
    let mut read_solver = || -> Result<SavedSolver, EngineError> {
        let count = r.u64()? as usize;
        let factored = if r.u64()? == 1 {
            let n = r.u64()? as usize;
            let row_ptr: Vec<usize> = r.f64s()?.into_iter().map(|x| x as usize).collect();
            let col: Vec<u32> = r.f64s()?.into_iter().map(|x| x as u32).collect();
            let val = r.f64s()?;
            if row_ptr.len() != n + 1
                || col.len() != val.len()
                || row_ptr.last() != Some(&col.len())
                || col.iter().any(|&c| c as usize >= n)
            {
                return Err(EngineError::Checkpoint(
                    "inconsistent preconditioner matrix".into(),
                ));
            }
            Some(Csr {
                n,
                row_ptr,
                col,
                val,
            })
        } else {
            None
        };
        // The LU's column order: a permutation of the factored matrix's unknowns.
        let order = if r.u64()? == 1 {
            let o: Vec<usize> = r.f64s()?.into_iter().map(|x| x as usize).collect();
            let n = factored.as_ref().map_or(0, |m| m.n);
            if !super::ordering::is_permutation(&o, n) {
                return Err(EngineError::Checkpoint(
                    "inconsistent preconditioner column order".into(),
                ));
            }
            Some(o)
        } else {
            None
        };
        let precision = match if v4 { 0 } else { r.u64()? } {
            0 => Precision::Double,
            1 => Precision::Single,
            _ => {
                return Err(EngineError::Checkpoint(
                    "unknown preconditioner precision".into(),
                ))
            }
        };
        Ok(SavedSolver {
            factored,
            order,
            precision,
            factorisations: count,
        })
    };
    let first = read_solver()?;
    let second = read_solver()?;
    sim.restore_solver([first, second])?;
    if !v5 {
        let text = |b: &[u8]| -> Result<String, EngineError> {
            String::from_utf8(b.to_vec())
                .map_err(|_| EngineError::Checkpoint("warning text".into()))
        };
        let area = r.f64()?;
        sim.quality.initial_area = area.is_finite().then_some(area);
        let contour = r.f64()?;
        sim.quality.initial_contour = contour.is_finite().then_some(contour);
        let mask = r.u64()?;
        sim.quality.touched = [0, 1, 2, 3].map(|k| mask >> k & 1 == 1);
        sim.quality.initial_walls =
            (mask >> 8 & 1 == 1).then(|| [4, 5, 6, 7].map(|k| mask >> k & 1 == 1));
        let count = r.u64()?;
        if count > 64 {
            return Err(EngineError::Checkpoint("too many warnings".into()));
        }
        for _ in 0..count {
            let name = text(r.bytes()?)?;
            let code = super::quality::WarningCode::from_name(&name)
                .ok_or_else(|| EngineError::Checkpoint(format!("warning code {name:?}")))?;
            let message = text(r.bytes()?)?;
            let time = r.f64()?;
            let side = text(r.bytes()?)?;
            sim.quality.seen.push(super::quality::Warning {
                code,
                message,
                time,
                side: (!side.is_empty()).then_some(side),
            });
        }
    }

    Ok(sim)
}
