//! Warnings about a result that are not failures (issue #7: a run must either run or say clearly
//! why not). A run that trips no guard can still end with numbers users must not read: a
//! capillary length the particles do not resolve where a contact line sits on a wall, a drop
//! whose equilibrium cap is too thin or too narrow for the cloud, a drop that has left the wall
//! it was to wet, a drop that has spread into a wall of the box it did not
//! touch at the start, a contour that no longer encloses the liquid, a container meniscus whose
//! fitted arc misses a wall, a drop or meniscus whose angle is still moving when the run ends.
//! Each is checked at every output record (the equilibrium cap at the first, the container's arc
//! and the settling at the final record) and reported once, with the simulated time it was
//! first seen, in `summary.json` `warnings`.
//!
//! The thresholds come from measured runs (`docs/STABILITY.md`): Bond 10 at R0/dx 8 and 10
//! (l_c = 2.5 and 3.2 spacings) spread into a film with width errors of +27 to +62 %, Bond 1 at
//! R0/dx 8 (l_c = 8 spacings) is within 5 %. The contour area of a resolved drop stays within
//! 10 % of its start (half-discs relaxing to 150 / 30 deg at R0/dx 10: -7 / -10 % for a moment
//! while the line moves; it is not the particles' area, which the lattice counts 6 % high for
//! a disc at R/dx 10); the one-particle film of Bond 100 at R0/dx 8 reaches -79 %.

use serde::{Deserialize, Serialize};

use super::diagnostics::Record;
use super::Simulation;
use crate::scene::Scene;

/// Fewest spacings per capillary length sqrt(sigma / (|delta rho| g)) where a contact line sits
/// on a wall under gravity.
pub const CAPILLARY_LENGTH_SPACINGS: f64 = 4.0;
/// Fewest smoothing lengths h in the height of the circular cap a drop on one wall relaxes to
/// (no gravity): a thinner film has no liquid interior in the colour smoothed over h.
pub const CAP_HEIGHT_H: f64 = 1.0;
/// Fewest smoothing lengths h in that cap's base: each contact line's wall stencil reaches h
/// along the wall, so a narrower base has the two lines' fits overlapping (150 deg at R0/dx 8
/// to 12: bases of 1.9 to 2.9 h, issue #4 note, session 17).
pub const CAP_BASE_H: f64 = 2.0;
/// Largest relative change of the liquid's particle area from the first record.
pub const AREA_CHANGE: f64 = 0.05;
/// Largest relative change of the area the c~ = 0.5 contour encloses from the first record.
pub const CONTOUR_CHANGE: f64 = 0.15;

/// Largest spread (max - min, deg) of a relaxing case's worse-side contact-angle error over the
/// closing [`SETTLE_FRACTION`] of a run for its final numbers to stand for the equilibrium: the
/// issue's goal precision (#4: 0.5 deg).
pub const SETTLE_DEG: f64 = 0.5;
/// The closing fraction of the run's time over which settling is judged.
pub const SETTLE_FRACTION: f64 = 0.2;
/// Fewest records in that window for a judgement (fewer say nothing about a trend).
pub const SETTLE_RECORDS: usize = 3;

/// Side names in the engine's order.
const SIDES: [&str; 4] = ["x_min", "x_max", "y_min", "y_max"];

/// What a warning saw; written in `summary.json` and the reports as its snake_case name
/// ([`WarningCode::as_str`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WarningCode {
    /// Fewer than [`CAPILLARY_LENGTH_SPACINGS`] spacings per capillary length where a contact
    /// line sits on a wall under gravity.
    CapillaryLengthUnresolved,
    /// The circular cap a drop on one wall relaxes to (no gravity) is lower than
    /// [`CAP_HEIGHT_H`] or narrower than [`CAP_BASE_H`] smoothing lengths.
    CapUnresolved,
    /// A wall the liquid touched is no longer met by the contour (a lifted drop).
    ContactLineLost,
    /// The liquid's particle area changed by more than [`AREA_CHANGE`].
    LiquidAreaChanged,
    /// The contour's area changed by more than [`CONTOUR_CHANGE`].
    ContourAreaChanged,
    /// The worse side's angle error still spread over more than [`SETTLE_DEG`] at the end.
    NotSettled,
    /// The liquid reached a wall it did not touch at the first record (a drop spreading into
    /// the side of its box).
    WallReached,
    /// At the final record, a container meniscus's fitted arc does not reach a wall (its angle
    /// there reads 0 or 180 deg, clamped).
    ArcMissesWall,
}

impl WarningCode {
    /// Every code, in the order the documentation lists them.
    pub const ALL: [WarningCode; 8] = [
        WarningCode::CapillaryLengthUnresolved,
        WarningCode::CapUnresolved,
        WarningCode::ContactLineLost,
        WarningCode::ArcMissesWall,
        WarningCode::WallReached,
        WarningCode::LiquidAreaChanged,
        WarningCode::ContourAreaChanged,
        WarningCode::NotSettled,
    ];

    /// The code's name as written (`contact_line_lost`, ...).
    pub fn as_str(self) -> &'static str {
        match self {
            WarningCode::CapillaryLengthUnresolved => "capillary_length_unresolved",
            WarningCode::CapUnresolved => "cap_unresolved",
            WarningCode::ContactLineLost => "contact_line_lost",
            WarningCode::LiquidAreaChanged => "liquid_area_changed",
            WarningCode::ContourAreaChanged => "contour_area_changed",
            WarningCode::NotSettled => "not_settled",
            WarningCode::WallReached => "wall_reached",
            WarningCode::ArcMissesWall => "arc_misses_wall",
        }
    }

    /// The code of a written name, if it is one.
    pub fn from_name(name: &str) -> Option<WarningCode> {
        WarningCode::ALL.into_iter().find(|c| c.as_str() == name)
    }
}

impl std::fmt::Display for WarningCode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One warning of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Warning {
    /// What was seen.
    pub code: WarningCode,
    /// The figures of the latest record where it was seen, and what they mean for the result.
    pub message: String,
    /// Simulated time (s) of the record where it was first seen.
    pub time: f64,
    /// The wall side it concerns, when one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub side: Option<String>,
}

/// What the warnings are computed from, carried across records (and checkpoints).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Quality {
    /// The liquid's particle area at the first record (m^2 per unit depth).
    pub initial_area: Option<f64>,
    /// The area the contour encloses at the first record (m^2 per unit depth).
    pub initial_contour: Option<f64>,
    /// Wall sides the liquid has touched at some record.
    pub touched: [bool; 4],
    /// Wall sides the liquid touched at the first record (None before it).
    pub initial_walls: Option<[bool; 4]>,
    /// Warnings seen, in the order first seen.
    pub seen: Vec<Warning>,
}

/// The capillary length and its resolution: Some((l_c, l_c / dx)) for a multiphase scene with
/// gravity and surface tension (delta rho: the largest density difference from `phases[0]`).
pub fn capillary_length(scene: &Scene, dx: f64) -> Option<(f64, f64)> {
    if !scene.is_multiphase() {
        return None;
    }
    // The shortest capillary length over the phases: the largest |G_k|.
    let gn = (1..scene.phases.len())
        .filter_map(|k| scene.capillary_gradient(k))
        .map(|[gx, gy]| (gx * gx + gy * gy).sqrt())
        .fold(0.0, f64::max);
    if gn <= 0.0 || !gn.is_finite() {
        return None;
    }
    let lc = 1.0 / gn.sqrt();
    Some((lc, lc / dx))
}

/// The first value seen becomes `initial`; a later one that differs from it by more than
/// `limit` (relative) is returned with it as (initial, now).
fn drifted(initial: &mut Option<f64>, now: Option<f64>, limit: f64) -> Option<(f64, f64)> {
    match (*initial, now) {
        (None, Some(v)) => {
            *initial = Some(v);
            None
        }
        (Some(v0), Some(v)) if (v / v0 - 1.0).abs() > limit => Some((v0, v)),
        _ => None,
    }
}

/// The distinct codes of `warnings`, in the order first seen (for the reports' status cells).
pub fn codes(warnings: &[Warning]) -> Vec<&'static str> {
    let mut codes: Vec<&'static str> = Vec::new();
    for w in warnings {
        if !codes.contains(&w.code.as_str()) {
            codes.push(w.code.as_str());
        }
    }
    codes
}

/// `*warned: code, code*` for a report's status cell; None without warnings.
pub fn warned_cell(warnings: &[Warning]) -> Option<String> {
    let codes = codes(warnings);
    (!codes.is_empty()).then(|| format!("*warned: {}*", codes.join(", ")))
}

impl Warning {
    /// The warning as a Markdown list item's text: `` `code` (t = first seen s): message ``.
    pub fn markdown(&self) -> String {
        format!(
            "`{}` (t = {:.4e} s): {}",
            self.code, self.time, self.message
        )
    }
}

impl std::fmt::Display for Warning {
    /// `code (t = first seen s): message`, as `meniscus run` prints it (the reports:
    /// [`Warning::markdown`]).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} (t = {:.4e} s): {}",
            self.code, self.time, self.message
        )
    }
}

impl Quality {
    /// Every warning, in the order first seen.
    pub fn warnings(&self) -> Vec<Warning> {
        self.seen.clone()
    }

    fn note(&mut self, code: WarningCode, side: Option<usize>, time: f64, message: String) {
        let side = side.map(|s| SIDES[s].to_string());
        if let Some(w) = self
            .seen
            .iter_mut()
            .find(|w| w.code == code && w.side == side)
        {
            // Keep the first time; the message carries the latest figures.
            w.message = message;
            return;
        }
        self.seen.push(Warning {
            code,
            message,
            time,
            side,
        });
    }

    /// At the first record: a drop (`drop`) touching one wall (`walls`) with no gravity relaxes to
    /// the circular cap of its particle area at that wall's angle (CASES.md). When that cap is
    /// lower than [`CAP_HEIGHT_H`] h (a small angle) or narrower than [`CAP_BASE_H`] h (a large
    /// one), the cloud cannot represent the equilibrium: warned `cap_unresolved`, with the
    /// spacing that would resolve it.
    fn check_cap(&mut self, sim: &Simulation, walls: [bool; 4], drop: bool) {
        let scene = sim.scene();
        let mut touched = (0..4).filter(|&s| walls[s]);
        let (Some(side), None) = (touched.next(), touched.next()) else {
            return;
        };
        if !drop || scene.gravity_vector().is_some() || scene.sigma().is_none() {
            return;
        }
        let Some(area) = self.initial_area else {
            return;
        };
        let theta = crate::cases::angle_of_side(scene, side);
        let (_, w, height) = crate::cases::circular_cap(area, theta.to_radians());
        let h = sim.h;
        // The spacing that gives both their smoothing lengths (h scales with the spacing).
        let need = sim.dx * (height / (CAP_HEIGHT_H * h)).min(w / (CAP_BASE_H * h));
        if height < CAP_HEIGHT_H * h || w < CAP_BASE_H * h {
            self.note(
                WarningCode::CapUnresolved,
                Some(side),
                sim.time,
                format!(
                    "the circular cap this drop relaxes to at {theta:.1} deg on the wall {} (its \
                     particle area {area:.4e} m^2, no gravity) is {:.2} h high and {:.2} h wide \
                     (h = {h:.4e} m); {}: its angles, width and height are not resolved \
                     (spacing <= {need:.4e} m)",
                    SIDES[side],
                    height / h,
                    w / h,
                    if height < CAP_HEIGHT_H * h {
                        format!(
                            "below {CAP_HEIGHT_H} h of height the film has no liquid interior in \
                             the smoothed colour"
                        )
                    } else {
                        format!(
                            "below {CAP_BASE_H} h of base the two contact lines' wall stencils \
                             overlap"
                        )
                    }
                ),
            );
        }
    }

    /// At the final record of a run that relaxes to an equilibrium (a sessile drop, a container's
    /// meniscus): `errors` holds (time s, worse-side |contact-angle error| deg) per record, in
    /// time order. When the records of the closing [`SETTLE_FRACTION`] of the run (at least
    /// [`SETTLE_RECORDS`] of them, all finite) spread over more than [`SETTLE_DEG`], the liquid
    /// is still relaxing or rocking and its final numbers are not the equilibrium's: warned
    /// `not_settled`.
    pub fn check_settled(&mut self, errors: &[[f64; 2]]) {
        let Some(&[t, last]) = errors.last() else {
            return;
        };
        // The records are in time order: the window is a tail of them.
        let from = (1.0 - SETTLE_FRACTION) * t;
        let window = &errors[errors.partition_point(|e| e[0] < from)..];
        if window.len() < SETTLE_RECORDS || !window.iter().all(|e| e[1].is_finite()) {
            return;
        }
        let (lo, hi) = window
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), e| {
                (lo.min(e[1]), hi.max(e[1]))
            });
        if hi - lo > SETTLE_DEG {
            let t0 = window[0][0];
            self.note(
                WarningCode::NotSettled,
                None,
                t,
                format!(
                    "the worse side's contact-angle error ranged over {lo:.2} .. {hi:.2} deg in \
                     the last {:.0} % of the run (t = {t0:.4e} .. {t:.4e} s; {last:.2} deg at \
                     the end), more than {SETTLE_DEG} deg: the liquid is still relaxing or \
                     rocking, so its final angles and shape are not the equilibrium's (a longer \
                     run would tell)",
                    100.0 * SETTLE_FRACTION
                ),
            );
        }
    }

    /// Check the state of output record `rec` (a record of `sim`).
    pub fn observe(&mut self, sim: &Simulation, rec: &Record) {
        let scene = sim.scene();
        if !scene.is_multiphase() {
            return;
        }
        let t = sim.time;
        let (dom, dx) = (sim.domain, sim.dx);
        let area = rec.get("liquid_area").filter(|a| a.is_finite() && *a > 0.0);
        if let Some((a0, a)) = drifted(&mut self.initial_area, area, AREA_CHANGE) {
            self.note(
                WarningCode::LiquidAreaChanged,
                None,
                t,
                format!(
                    "the liquid's particle area is {a:.4e} m^2 at t = {t:.4e} s against {a0:.4e} \
                     m^2 at the start ({:+.1} %): particle management has added or removed \
                     liquid",
                    100.0 * (a / a0 - 1.0)
                ),
            );
        }
        // A layer or a meniscus between opposite sides has no closed contour: the checks of a
        // drop's contour apply when the interface spans less than the box on both axes.
        let drop = ["x_extent", "y_extent"].iter().enumerate().all(|(k, key)| {
            rec.get(key)
                .is_some_and(|e| e.is_finite() && e < dom.max[k] - dom.min[k] - 4.0 * dx)
        });
        let contour = rec
            .get("liquid_area_contour")
            .filter(|c| c.is_finite() && *c > 0.0 && drop);
        if let Some((c0, c)) = drifted(&mut self.initial_contour, contour, CONTOUR_CHANGE) {
            self.note(
                WarningCode::ContourAreaChanged,
                None,
                t,
                format!(
                    "the c~ = 0.5 contour encloses {c:.4e} m^2 at t = {t:.4e} s against {c0:.4e} \
                     m^2 at the start ({:+.1} %; the liquid particles' area {}): the interface \
                     is no longer one resolved closed curve (a film thinner than the smoothing \
                     length, or the liquid broke up), so the contour's angles, width and height \
                     do not describe it",
                    100.0 * (c / c0 - 1.0),
                    match (area, self.initial_area) {
                        (Some(a), Some(a0)) => format!("{:+.1} %", 100.0 * (a / a0 - 1.0)),
                        _ => "unknown".into(),
                    }
                ),
            );
        }
        let nw = sim.parts.n_wall;
        if nw == 0 {
            return;
        }
        let initial = self.initial_walls;
        let mut now = [false; 4];
        for (s, b) in scene.sides().iter().enumerate() {
            if !b.is_wall() {
                continue;
            }
            // (liquid, background) within 1.5 spacings of the wall.
            let (mut liquid, mut background) = (false, false);
            for i in nw..sim.parts.len() {
                if dom.distance_to_side(s, sim.parts.x[i]) < 1.5 * dx {
                    if sim.parts.phase[i] == 0 {
                        background = true;
                    } else {
                        liquid = true;
                    }
                }
            }
            if liquid && background {
                // A contact line on this wall: its shape under gravity is set by l_c.
                if let Some((lc, per)) = capillary_length(scene, dx) {
                    if per < CAPILLARY_LENGTH_SPACINGS {
                        self.note(
                            WarningCode::CapillaryLengthUnresolved,
                            None,
                            t,
                            format!(
                                "the interface meets the wall {} under gravity, and the \
                                 capillary length sqrt(sigma / (delta rho g)) = {lc:.4e} m is \
                                 {per:.2} spacings; a puddle or meniscus (heights of order \
                                 l_c) needs at least {CAPILLARY_LENGTH_SPACINGS} (spacing <= \
                                 {:.4e} m): its height, width and angles are not resolved",
                                SIDES[s],
                                lc / CAPILLARY_LENGTH_SPACINGS
                            ),
                        );
                    }
                }
            }
            now[s] = liquid;
            if liquid && initial.is_some_and(|w| !w[s]) {
                self.note(
                    WarningCode::WallReached,
                    Some(s),
                    t,
                    format!(
                        "liquid within 1.5 spacings of the wall {} at t = {t:.4e} s, which the \
                         liquid did not touch at the start: the drop has spread or drifted into \
                         another wall of its box and is confined by it, so its angles, width \
                         and height are not those of the free drop (a wider box would tell; \
                         the sessile-drop preset's `margin`)",
                        SIDES[s]
                    ),
                );
            }
            if liquid {
                self.touched[s] = true;
            } else if self.touched[s] {
                self.note(
                    WarningCode::ContactLineLost,
                    Some(s),
                    t,
                    format!(
                        "the liquid has left the wall {} (it touched it earlier; no liquid \
                         particle within 1.5 spacings at t = {t:.4e} s): the drop dewetted or \
                         lifted off, and no contact angle is measured there",
                        SIDES[s]
                    ),
                );
            }
        }
        if initial.is_none() {
            self.initial_walls = Some(now);
            self.check_cap(sim, now, drop);
        }
        // A container's meniscus (a liquid spanning the box between two walls) at the final
        // record: its one fitted arc misses a wall, and the reported angle there is the clamp's,
        // not a measurement (earlier records are a transient's: the 150 deg meniscus at W/dx 16
        // is a near-semicircle at t = 0.5 reference times only).
        let axis = rec
            .get("contact_wall")
            .filter(|w| w.is_finite() && !drop && sim.finished());
        if let Some(w) = axis {
            let first = (w as usize).min(2);
            for (key, s) in [
                ("contact_angle_left", first),
                ("contact_angle_right", first + 1),
            ] {
                if let Some(a) = rec.get(key).filter(|a| *a == 0.0 || *a == 180.0) {
                    self.note(
                        WarningCode::ArcMissesWall,
                        Some(s),
                        t,
                        format!(
                            "the meniscus's fitted arc does not reach the wall {} at t = {t:.4e} \
                            s (a near-semicircle off the middle of the gap): its angle there \
                            reads {a:.0} deg, clamped, not measured; read \
                            contact_angle_height_width (the angle of the cap of chord W and \
                            the meniscus depth) and the local angle at the other wall",
                            SIDES[s]
                        ),
                    );
                }
            }
        }
        // One contact line of a drop on a wall: its half's fitted circle no longer meets the
        // wall (the angle is clamped to 180 deg).
        let wall = rec.get("contact_wall").filter(|w| w.is_finite());
        if let (Some(w), true) = (wall, drop) {
            let s = (w as usize).min(3);
            for (key, half) in [
                ("contact_angle_left", "left"),
                ("contact_angle_right", "right"),
            ] {
                if rec.get(key) == Some(180.0) {
                    self.note(
                        WarningCode::ContactLineLost,
                        Some(s),
                        t,
                        format!(
                            "the {half} half of the drop on {} does not meet the wall at \
                             t = {t:.4e} s (its fitted circle lies above it; the angle reads \
                             180 deg): that contact line was lost",
                            SIDES[s]
                        ),
                    );
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_warning_is_kept_once_with_its_first_time() {
        let mut q = Quality::default();
        q.note(WarningCode::ContactLineLost, Some(2), 0.5, "a".into());
        q.note(WarningCode::ContactLineLost, Some(2), 0.7, "b".into());
        q.note(WarningCode::ContactLineLost, Some(0), 0.9, "c".into());
        let w = q.warnings();
        assert_eq!(w.len(), 2);
        assert_eq!((w[0].time, w[0].message.as_str()), (0.5, "b"));
        assert_eq!(w[0].side.as_deref(), Some("y_min"));
        assert_eq!(w[1].side.as_deref(), Some("x_min"));
    }

    #[test]
    fn settling_is_judged_on_the_closing_fifth_of_the_run() {
        // Every third record of the force scheme's 30 deg drop at R0/dx 10 to t = 6 (seed 0;
        // the full run reads 2.78 .. 3.64 deg over t >= 4.8): spread 0.77 over t >= 4.8.
        let rocking = [
            [4.5, 3.29],
            [4.95, 3.11],
            [5.4, 3.55],
            [5.85, 2.78],
            [6.0, 2.85],
        ];
        let mut q = Quality::default();
        q.check_settled(&rocking);
        let w = q.warnings();
        assert_eq!(w.len(), 1);
        assert_eq!((w[0].code, w[0].time), (WarningCode::NotSettled, 6.0));
        assert!(
            w[0].message.contains("2.78 .. 3.55 deg"),
            "{}",
            w[0].message
        );
        // An exact cap at rest: 0.01 deg of spread.
        let mut q = Quality::default();
        q.check_settled(&[[0.0, 0.02], [16.0, 0.02], [18.0, 0.01], [20.0, 0.02]]);
        assert!(q.warnings().is_empty());
        // The spread before the window does not count; nor do too few records, or a lost line.
        let mut q = Quality::default();
        q.check_settled(&[[1.0, 9.0], [8.5, 0.3], [9.0, 0.4], [10.0, 0.35]]);
        q.check_settled(&[[1.0, 0.0], [9.0, 0.1], [10.0, 3.0]]);
        q.check_settled(&[[8.0, 0.0], [9.0, f64::INFINITY], [10.0, 3.0]]);
        assert!(q.warnings().is_empty());
        // Just past the limit: warned.
        q.check_settled(&[[8.0, 0.1], [9.0, 0.2], [10.0, 0.1 + SETTLE_DEG + 1e-9]]);
        assert_eq!(q.warnings().len(), 1);
    }
}
