//! Small vector helpers and the axis-aligned bounding box.

/// A point or vector in 3D.
pub type Vec3 = [f64; 3];

pub(crate) fn dot(a: Vec3, b: Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(crate) fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(crate) fn cross(a: Vec3, b: Vec3) -> Vec3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

pub(crate) fn norm(a: Vec3) -> f64 {
    dot(a, a).sqrt()
}

/// An axis-aligned bounding box `[min, max]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Smallest coordinates.
    pub min: Vec3,
    /// Largest coordinates.
    pub max: Vec3,
}

impl Aabb {
    /// The empty box: growing it by a point gives that point.
    pub fn empty() -> Self {
        Self { min: [f64::INFINITY; 3], max: [f64::NEG_INFINITY; 3] }
    }

    /// Whether no point was added.
    pub fn is_empty(&self) -> bool {
        (0..3).any(|k| self.min[k] > self.max[k])
    }

    /// Grows the box to contain `p`.
    pub fn add(&mut self, p: Vec3) {
        for (k, c) in p.into_iter().enumerate() {
            self.min[k] = self.min[k].min(c);
            self.max[k] = self.max[k].max(c);
        }
    }

    /// The smallest box containing both.
    pub fn union(&self, other: &Aabb) -> Aabb {
        Aabb {
            min: std::array::from_fn(|k| self.min[k].min(other.min[k])),
            max: std::array::from_fn(|k| self.max[k].max(other.max[k])),
        }
    }

    /// The common part of both (empty when they do not meet).
    pub fn intersection(&self, other: &Aabb) -> Aabb {
        let b = Aabb {
            min: std::array::from_fn(|k| self.min[k].max(other.min[k])),
            max: std::array::from_fn(|k| self.max[k].min(other.max[k])),
        };
        if b.is_empty() {
            Aabb::empty()
        } else {
            b
        }
    }

    /// The box grown by `e[k]` on both sides along each axis `k`; an empty box stays empty.
    pub fn grown(&self, e: Vec3) -> Aabb {
        if self.is_empty() {
            return *self;
        }
        Aabb {
            min: std::array::from_fn(|k| self.min[k] - e[k]),
            max: std::array::from_fn(|k| self.max[k] + e[k]),
        }
    }

    /// Side lengths.
    pub fn extent(&self) -> Vec3 {
        sub(self.max, self.min)
    }

    /// The eight corners.
    pub fn corners(&self) -> [Vec3; 8] {
        let (a, b) = (self.min, self.max);
        std::array::from_fn(|c| {
            [
                if c & 1 == 0 { a[0] } else { b[0] },
                if c & 2 == 0 { a[1] } else { b[1] },
                if c & 4 == 0 { a[2] } else { b[2] },
            ]
        })
    }

    /// `[[xmin, ymin, zmin], [xmax, ymax, zmax]]`, the layout of the `bbox` stats key.
    pub fn to_array(&self) -> [[f64; 3]; 2] {
        [self.min, self.max]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn union_with_the_empty_box_is_the_identity() {
        let b = Aabb { min: [0.0, 1.0, 2.0], max: [3.0, 4.0, 5.0] };
        assert_eq!(b.union(&Aabb::empty()), b);
        assert_eq!(Aabb::empty().union(&b), b);
        assert!(Aabb::empty().union(&Aabb::empty()).is_empty());
    }
}
