//! The box and its periodic images.

/// Spatial dimension of the engine today. Stencils and the Taylor basis are written for it; the
/// scene format and the service already carry `dimension`.
pub const DIM: usize = 2;

/// A point or vector.
pub type Vec2 = [f64; DIM];

/// The box [min, max] with per-axis periodicity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Box2 {
    /// Lower corner (m).
    pub min: Vec2,
    /// Upper corner (m).
    pub max: Vec2,
    /// Periodic axes.
    pub periodic: [bool; DIM],
}

impl Box2 {
    /// Distance (m) from x into the box from side `side` (0 x_min, 1 x_max, 2 y_min, 3 y_max).
    pub fn distance_to_side(&self, side: usize, x: Vec2) -> f64 {
        match side {
            0 => x[0] - self.min[0],
            1 => self.max[0] - x[0],
            2 => x[1] - self.min[1],
            _ => self.max[1] - x[1],
        }
    }

    /// Extent along each axis (m).
    pub fn extent(&self) -> Vec2 {
        [self.max[0] - self.min[0], self.max[1] - self.min[1]]
    }

    /// The offset b - a with the minimum-image convention on periodic axes.
    #[inline]
    pub fn offset(&self, a: Vec2, b: Vec2) -> Vec2 {
        let mut d = [b[0] - a[0], b[1] - a[1]];
        for k in 0..DIM {
            if self.periodic[k] {
                let l = self.max[k] - self.min[k];
                if d[k] > 0.5 * l {
                    d[k] -= l;
                } else if d[k] < -0.5 * l {
                    d[k] += l;
                }
            }
        }
        d
    }

    /// Wrap a position into the box on periodic axes.
    #[inline]
    pub fn wrap(&self, mut x: Vec2) -> Vec2 {
        for k in 0..DIM {
            if self.periodic[k] {
                let l = self.max[k] - self.min[k];
                while x[k] < self.min[k] {
                    x[k] += l;
                }
                while x[k] >= self.max[k] {
                    x[k] -= l;
                }
            }
        }
        x
    }

    /// True when `x` lies inside the closed box (with tolerance `tol` on non-periodic axes).
    pub fn contains(&self, x: Vec2, tol: f64) -> bool {
        (0..DIM)
            .all(|k| self.periodic[k] || (x[k] >= self.min[k] - tol && x[k] <= self.max[k] + tol))
    }
}

/// Squared norm.
#[inline]
pub fn norm2(a: Vec2) -> f64 {
    a[0] * a[0] + a[1] * a[1]
}
