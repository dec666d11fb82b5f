//! The tool of an offset as users name it: a family, the ball approximation, or a tool's own
//! generators, each scaled to a radius by [`Shape::zonotope`]. The command line, the Python
//! package and scenes all parse their `shape` into this one type.

use std::fmt;
use std::str::FromStr;

use crate::error::{Error, Result};
use crate::geometry::Vec3;
use crate::zonotope::{Fit, Zonotope};

/// The four zonotope families of the paper (Figure 7).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Family {
    /// 3 generators along the axes.
    Cube,
    /// 4 generators along the body diagonals.
    RhombicDodecahedron,
    /// 6 generators along the face diagonals.
    TruncatedOctahedron,
    /// 9 generators: the axes and the face diagonals.
    TruncatedCuboctahedron,
}

impl Family {
    /// Every family, in the order messages list them.
    pub const ALL: [Family; 4] = [
        Family::Cube,
        Family::RhombicDodecahedron,
        Family::TruncatedOctahedron,
        Family::TruncatedCuboctahedron,
    ];

    /// `cube`, `rhombic-dodecahedron`, `truncated-octahedron` or `truncated-cuboctahedron`.
    pub fn as_str(self) -> &'static str {
        match self {
            Family::Cube => "cube",
            Family::RhombicDodecahedron => "rhombic-dodecahedron",
            Family::TruncatedOctahedron => "truncated-octahedron",
            Family::TruncatedCuboctahedron => "truncated-cuboctahedron",
        }
    }

    /// The family's zonotope scaled to `fit` the ball of radius `r`.
    pub fn zonotope(self, r: f64, fit: Fit) -> Result<Zonotope> {
        match self {
            Family::Cube => Zonotope::cube(r, fit),
            Family::RhombicDodecahedron => Zonotope::rhombic_dodecahedron(r, fit),
            Family::TruncatedOctahedron => Zonotope::truncated_octahedron(r, fit),
            Family::TruncatedCuboctahedron => Zonotope::truncated_cuboctahedron(r, fit),
        }
    }
}

impl FromStr for Family {
    type Err = Error;

    fn from_str(s: &str) -> Result<Family> {
        Family::ALL.into_iter().find(|f| f.as_str() == s).ok_or_else(|| unknown_shape(s))
    }
}

impl FromStr for Fit {
    type Err = Error;

    /// `inside`, `outside` or `best`.
    fn from_str(s: &str) -> Result<Fit> {
        match s {
            "inside" => Ok(Fit::Inside),
            "outside" => Ok(Fit::Outside),
            "best" => Ok(Fit::Best),
            _ => Err(Error::InvalidParameter(format!(
                "unknown fit '{s}' (expected inside, outside or best)"
            ))),
        }
    }
}

impl Fit {
    /// `inside`, `outside` or `best`.
    pub fn as_str(self) -> &'static str {
        match self {
            Fit::Inside => "inside",
            Fit::Outside => "outside",
            Fit::Best => "best",
        }
    }
}

fn unknown_shape(s: &str) -> Error {
    Error::InvalidParameter(format!(
        "unknown shape '{s}' (expected cube, rhombic-dodecahedron, truncated-octahedron, \
         truncated-cuboctahedron, ball or g:X,Y,Z;...)"
    ))
}

/// What an offset is by, at every radius.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A family scaled to fit the ball of each radius.
    Family(Family, Fit),
    /// The ball approximation ([`Zonotope::ball`]) within `tolerance` of the ball of each
    /// radius `r` (`None`: `r / 10`).
    Ball {
        /// The largest Hausdorff distance to the ball, or `None` for a tenth of the radius.
        tolerance: Option<f64>,
        /// How the approximation is scaled against the ball.
        fit: Fit,
    },
    /// A tool given by its generators at radius 1, scaled by each radius.
    Tool(Zonotope),
}

impl Default for Shape {
    /// The ball within a tenth of the radius, best fit: what every front end offsets by when
    /// no shape is named.
    fn default() -> Shape {
        Shape::Ball { tolerance: None, fit: Fit::Best }
    }
}

impl Shape {
    /// A shape named as the command line and Python take it: a family name, `ball`, or a tool
    /// `g:X,Y,Z;...` ([`Zonotope::parse_tool`]); `fit` applies to the families and the ball,
    /// `tolerance` to the ball only (positive and finite).
    pub fn parse(spec: &str, fit: Fit, tolerance: Option<f64>) -> Result<Shape> {
        if let Some(t) = tolerance.filter(|t| !(*t > 0.0 && t.is_finite())) {
            return Err(Error::InvalidParameter(format!(
                "ball tolerance {t} must be positive and finite"
            )));
        }
        if spec.starts_with("g:") {
            return Ok(Shape::Tool(Zonotope::parse_tool(spec)?));
        }
        if spec == "ball" {
            return Ok(Shape::Ball { tolerance, fit });
        }
        Ok(Shape::Family(spec.parse()?, fit))
    }

    /// A tool from its generators at radius 1.
    pub fn tool(generators: Vec<Vec3>) -> Result<Shape> {
        Ok(Shape::Tool(Zonotope::from_generators(generators)?))
    }

    /// The zonotope of radius `r` (positive and finite).
    pub fn zonotope(&self, r: f64) -> Result<Zonotope> {
        match self {
            Shape::Family(family, fit) => family.zonotope(r, *fit),
            Shape::Ball { tolerance, fit } => {
                Zonotope::ball(r, tolerance.unwrap_or(r / 10.0), *fit)
            }
            Shape::Tool(unit) => {
                let in_range = r.is_finite()
                    && r > 0.0
                    && unit.generators().iter().all(|g| {
                        let l = g.iter().map(|c| (c * r) * (c * r)).sum::<f64>().sqrt();
                        l.is_finite() && l > 0.0
                    });
                if !in_range {
                    return Err(Error::InvalidParameter(format!(
                        "radius {r} scales the tool's generators out of range"
                    )));
                }
                Ok(unit.scaled(r))
            }
        }
    }

    /// The tolerance of the ball approximation of radius `r`, or `None` for a family or a
    /// tool (which are what was asked for, not approximations).
    pub fn ball_tolerance(&self, r: f64) -> Option<f64> {
        match self {
            Shape::Ball { tolerance, .. } => Some(tolerance.unwrap_or(r / 10.0)),
            _ => None,
        }
    }

    /// The fit of a family or the ball (`None` for a tool).
    pub fn fit(&self) -> Option<Fit> {
        match self {
            Shape::Family(_, fit) | Shape::Ball { fit, .. } => Some(*fit),
            Shape::Tool(_) => None,
        }
    }

    /// The shape's name in reports: the family's, `ball`, or `generators`.
    pub fn name(&self) -> &'static str {
        match self {
            Shape::Family(family, _) => family.as_str(),
            Shape::Ball { .. } => "ball",
            Shape::Tool(_) => "generators",
        }
    }
}

impl fmt::Display for Shape {
    /// The spec [`Shape::parse`] reads back (a tool as `g:X,Y,Z;...`, exact to the last bit).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Shape::Tool(z) => {
                let items: Vec<String> = z
                    .generators()
                    .iter()
                    .map(|g| format!("{:?},{:?},{:?}", g[0], g[1], g[2]))
                    .collect();
                write!(f, "g:{}", items.join(";"))
            }
            _ => f.pad(self.name()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_read_back_and_make_the_zonotopes_they_name() {
        for family in Family::ALL {
            assert_eq!(family.as_str().parse::<Family>().unwrap(), family);
            let s = Shape::parse(family.as_str(), Fit::Inside, None).unwrap();
            assert_eq!(s.zonotope(2.0).unwrap(), family.zonotope(2.0, Fit::Inside).unwrap());
            assert_eq!(s.ball_tolerance(2.0), None);
        }
        for fit in [Fit::Inside, Fit::Outside, Fit::Best] {
            assert_eq!(fit.as_str().parse::<Fit>().unwrap(), fit);
        }
        let ball = Shape::parse("ball", Fit::Best, None).unwrap();
        assert_eq!(ball, Shape::default());
        assert_eq!(ball.ball_tolerance(3.0), Some(0.3));
        assert!(ball.zonotope(3.0).unwrap().hausdorff_to_ball(3.0) <= 0.3);
        let tight = Shape::parse("ball", Fit::Outside, Some(0.05)).unwrap();
        assert!(tight.zonotope(1.0).unwrap().hausdorff_to_ball(1.0) <= 0.05);
    }

    #[test]
    fn a_tool_scales_by_the_radius_and_prints_back_exactly() {
        let tool = Shape::parse("g:1,0,0; 0.1,0.7,0.3", Fit::Best, None).unwrap();
        let z = tool.zonotope(2.5).unwrap();
        assert_eq!(z.generators(), &[[2.5, 0.0, 0.0], [0.25, 1.75, 0.75]]);
        let again = Shape::parse(&tool.to_string(), Fit::Best, None).unwrap();
        assert_eq!(again, tool);
        assert_eq!(tool.name(), "generators");
        assert!(tool.zonotope(f64::INFINITY).is_err());
    }

    #[test]
    fn unknown_names_fits_and_bad_tolerances_are_errors() {
        let e = Shape::parse("sphere", Fit::Best, None).unwrap_err().to_string();
        assert!(e.contains("unknown shape 'sphere'"), "{e}");
        assert!("snug".parse::<Fit>().is_err());
        assert!(Shape::parse("ball", Fit::Best, Some(0.0)).is_err());
        assert!(Shape::parse("ball", Fit::Best, Some(f64::NAN)).is_err());
    }
}
