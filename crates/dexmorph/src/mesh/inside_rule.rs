//! Which points a mesh bounds: the strict rule for closed, oriented meshes, the generalized
//! winding number for the others, and the repair that comes first.
//!
//! - `strict`: the solid is where the winding count along a ray is positive; a ray whose
//!   count does not return to zero (an open or inconsistently oriented mesh) is an error
//!   ([`crate::Error::Unbalanced`]) unless dropped on request.
//! - `winding`: the solid is where the generalized winding number is at least 1/2
//!   ([`crate::sample::dexelize_winding`]), after the orientation repair
//!   ([`crate::mesh::repair_mesh`]).
//! - `auto` (the default): the mesh as it is under the strict rule when it is closed,
//!   consistently oriented and every shell faces the way its nesting says (then the grid is
//!   bit for bit the strict one); otherwise the repaired mesh, under the strict rule when the
//!   repair closed and oriented it (so the exact mesh path can run on it), else the winding
//!   rule.
//!
//! Welding by a tolerance ([`Mesh::welded`]) comes before both, for polygon soups whose
//! copies of a vertex differ by a rounding.

use std::fmt;
use std::str::FromStr;

use crate::error::{Error, Result};
use crate::mesh::mesh_topology::MeshInfo;
use crate::mesh::repair_mesh::{repair_mesh, RepairReport};
use crate::mesh::Mesh;

/// The rule that says which points a mesh bounds (module documentation).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub enum InsideRule {
    /// Strict where the mesh is closed and oriented, else repaired, then the winding rule
    /// where the repair leaves it open.
    #[default]
    Auto,
    /// Positive winding count; unbalanced rays are an error.
    Strict,
    /// Generalized winding number at least 1/2, after repair.
    Winding,
}

impl InsideRule {
    /// The rule's name: `auto`, `strict` or `winding`.
    pub fn as_str(self) -> &'static str {
        match self {
            InsideRule::Auto => "auto",
            InsideRule::Strict => "strict",
            InsideRule::Winding => "winding",
        }
    }
}

impl fmt::Display for InsideRule {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for InsideRule {
    type Err = Error;

    fn from_str(s: &str) -> Result<InsideRule> {
        match s {
            "auto" => Ok(InsideRule::Auto),
            "strict" => Ok(InsideRule::Strict),
            "winding" => Ok(InsideRule::Winding),
            other => Err(Error::InvalidParameter(format!(
                "unknown inside rule {other:?} (expected auto, strict or winding)"
            ))),
        }
    }
}

/// What [`Mesh::with_inside_rule`] found and did.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct InsideReport {
    /// The rule asked for.
    pub asked: &'static str,
    /// The rule the mesh's samplings run: `strict` or `winding`.
    pub ran: &'static str,
    /// Whether the mesh was repaired (triangles or shells flipped, duplicated shells removed).
    pub repaired: bool,
    /// The repair's findings (for the strict rule asked for, only the edge counts).
    #[serde(flatten)]
    pub repair: RepairReport,
    /// Vertices merged into others by the welding tolerance.
    pub welded_vertices: usize,
}

impl Mesh {
    /// The mesh welded by `weld` (when given: [`Mesh::welded`]), then made ready for `rule`
    /// (module documentation): repaired where `rule` asks, and marked with the rule its
    /// samplings run ([`Mesh::uses_winding_rule`]).
    ///
    /// Fails only on a welding tolerance that is not finite and positive, or when welding
    /// leaves no triangle.
    pub fn with_inside_rule(
        self,
        rule: InsideRule,
        weld: Option<f64>,
    ) -> Result<(Mesh, InsideReport)> {
        let (mesh, welded_vertices) = match weld {
            Some(t) => self.welded(t)?,
            None => (self, 0),
        };
        let report = |ran: &'static str, repaired: bool, repair: RepairReport| InsideReport {
            asked: rule.as_str(),
            ran,
            repaired,
            repair,
            welded_vertices,
        };
        if rule == InsideRule::Strict {
            let info = MeshInfo::of(&mesh);
            let repair = RepairReport {
                boundary_edges: info.boundary_edges,
                non_manifold_edges: info.non_manifold_edges,
                ..RepairReport::default()
            };
            return Ok((mesh, report("strict", false, repair)));
        }
        let (repaired, found) = repair_mesh(&mesh);
        let changed = found.triangles_flipped > 0
            || found.components_flipped > 0
            || found.duplicated_shells > 0;
        let mut mesh = if changed { repaired } else { mesh };
        // The repair's figures are of its result: no net boundary (a misoriented edge has net
        // use 2) and no edge of more than two triangles is a closed, oriented mesh.
        let closed = found.boundary_edges == 0 && found.non_manifold_edges == 0;
        let winding = rule == InsideRule::Winding || !closed;
        mesh.winding = winding;
        let ran = if winding { "winding" } else { "strict" };
        Ok((mesh, report(ran, changed, found)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::primitives::{cuboid, icosphere};
    use crate::mesh::MeshBuffer;

    #[test]
    fn rules_parse_and_print() {
        for r in [InsideRule::Auto, InsideRule::Strict, InsideRule::Winding] {
            assert_eq!(r.as_str().parse::<InsideRule>().unwrap(), r);
        }
        let e = "inside".parse::<InsideRule>().unwrap_err().to_string();
        assert!(e.contains("auto, strict or winding"), "{e}");
    }

    #[test]
    fn a_closed_oriented_mesh_stays_as_it_is_under_auto() {
        let mesh = Mesh::new(icosphere([0.0; 3], 1.0, 2)).unwrap();
        let (same, report) = mesh.clone().with_inside_rule(InsideRule::Auto, None).unwrap();
        assert_eq!(same, mesh);
        assert!(!same.uses_winding_rule());
        assert_eq!(
            (report.ran, report.repaired, report.repair.boundary_edges),
            ("strict", false, 0)
        );
    }

    #[test]
    fn an_open_mesh_takes_the_winding_rule_and_strict_keeps_it_as_it_is() {
        let mut b = cuboid([0.0; 3], [1.0; 3]);
        b.triangles.pop();
        let open = Mesh::new(b).unwrap();
        let (m, report) = open.clone().with_inside_rule(InsideRule::Auto, None).unwrap();
        assert!(m.uses_winding_rule());
        assert_eq!(
            (report.ran, report.repair.boundary_edges, report.repair.boundary_loops),
            ("winding", 3, 1)
        );
        let (s, report) = open.with_inside_rule(InsideRule::Strict, None).unwrap();
        assert!(!s.uses_winding_rule());
        assert_eq!((report.ran, report.repair.boundary_edges), ("strict", 3));
    }

    #[test]
    fn a_flipped_closed_mesh_is_repaired_and_runs_strict() {
        let mut b = cuboid([0.0; 3], [1.0; 3]);
        b.triangles[3].swap(1, 2);
        let (m, report) = Mesh::new(b).unwrap().with_inside_rule(InsideRule::Auto, None).unwrap();
        assert!(report.repaired && !m.uses_winding_rule());
        assert_eq!(report.ran, "strict");
        assert!(MeshInfo::of(&m).oriented);
    }

    #[test]
    fn a_soup_is_welded_first() {
        let b = cuboid([0.0; 3], [1.0; 3]);
        let mut soup = MeshBuffer::default();
        for (k, t) in b.triangles.iter().enumerate() {
            for (c, &v) in t.iter().enumerate() {
                let jitter = 1e-7 * ((k * 3 + c) % 5) as f64;
                soup.vertices.push(b.vertices[v as usize].map(|x| x + jitter));
            }
            let n = soup.vertices.len() as u32;
            soup.triangles.push([n - 3, n - 2, n - 1]);
        }
        let (m, report) =
            Mesh::new(soup).unwrap().with_inside_rule(InsideRule::Auto, Some(1e-5)).unwrap();
        assert_eq!(m.vertices().len(), 8);
        assert_eq!(report.ran, "strict");
        assert!(report.welded_vertices > 0);
    }
}
