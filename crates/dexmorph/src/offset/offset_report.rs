//! The report of an offset, one schema for every front end: the command line writes it as
//! `dexmorph offset --json` (with its timing and file names around it), Python returns it as the
//! dict of `dexmorph.offset(..., report=True)` (with its timing). Both serialize this one
//! struct, so a key cannot differ between them.

use serde::{Serialize, Serializer};

use crate::offset::{
    ChainStep, Elementary, ErrorBound, MeshTool, Method, Offset, OffsetOptions, Operation, Run,
    SegmentMethod,
};
use crate::sample::memory_estimate::MemoryEstimate;
use crate::zonotope::{Fit, Zonotope};
use crate::Vec3;

/// What an offset did, for reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OffsetReport {
    /// The shape's name ([`crate::Shape::name`]), or what a front end calls a tool of its own
    /// (Python's `factory`).
    pub shape: String,
    /// The fit asked for (reported for every shape, even those it does not apply to).
    pub fit: Fit,
    /// Each operation with the zonotope it used.
    pub operations: Vec<OperationReport>,
    /// Every segment operation in the order it ran ([`Offset::chain`]).
    pub chain: Vec<ChainStep>,
    /// How many resamplings ran.
    pub resamplings: usize,
    /// Rays of the first dexelization that ended unbalanced (dropped).
    pub unbalanced_rays: u64,
    /// The method asked for.
    pub method: Method,
    /// The runs of the chain, in order, with the path each took.
    pub runs: Vec<Run>,
    /// Mesh path: the bound of its surface's dexelization.
    pub memory_estimate: Option<MemoryEstimate>,
    /// The memory limit in force, bytes ([`OffsetOptions::memory_limit`]).
    pub max_memory: Option<u64>,
    /// [`Method::Auto`]: why the mesh path was not taken, when it was not.
    pub mesh_declined: Option<String>,
    /// The zonotopes the mesh path ran, when it ran.
    pub mesh_tool: Option<MeshTool>,
    /// The refinement of the output lattice the dexel steps ran on (odd; 1 for none).
    pub oversample: usize,
    /// How far the result may be from the exact offset.
    pub error_bound: ErrorBound,
    /// What the caller should hear about: the offset's own warnings, then the bound's
    /// ([`ErrorBound::warning`]).
    pub warnings: Vec<String>,
}

/// One operation of an offset with its zonotope.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OperationReport {
    /// The operation's kind ([`Operation::as_str`]).
    pub op: &'static str,
    /// Its radius.
    pub radius: f64,
    /// The zonotope's generators (none for radius 0, the identity).
    pub generators: Vec<Vec3>,
    /// The zonotope's Hausdorff distance to the ball of the radius (0 for radius 0).
    pub hausdorff_to_ball: f64,
}

impl OffsetReport {
    /// The report of `offset`, the result of `ops` by `zonotopes` (one per operation, `None` for
    /// radius 0) named `shape` with `fit`, run with `options`, whose error bound is `bound`
    /// ([`Offset::error_bound`]).
    pub fn new(
        offset: &Offset,
        ops: &[Operation],
        zonotopes: &[Option<Zonotope>],
        shape: &str,
        fit: Fit,
        options: &OffsetOptions,
        bound: ErrorBound,
    ) -> OffsetReport {
        let operations = ops
            .iter()
            .zip(zonotopes)
            .map(|(&op, z)| OperationReport {
                op: op.as_str(),
                radius: op.radius(),
                generators: z.as_ref().map(|z| z.generators().to_vec()).unwrap_or_default(),
                hausdorff_to_ball: z.as_ref().map_or(0.0, |z| z.hausdorff_to_ball(op.radius())),
            })
            .collect();
        let mut warnings = offset.warnings.clone();
        warnings.extend(bound.warning());
        OffsetReport {
            shape: shape.to_owned(),
            fit,
            operations,
            chain: offset.chain.clone(),
            resamplings: offset.resamplings,
            unbalanced_rays: offset.unbalanced_rays,
            method: options.method,
            runs: offset.runs.clone(),
            memory_estimate: offset.memory_estimate,
            max_memory: options.memory_limit(),
            mesh_declined: offset.mesh_declined.clone(),
            mesh_tool: offset.mesh_tool,
            oversample: offset.oversample,
            error_bound: bound,
            warnings,
        }
    }
}

/// Serializes enums as their names (`as_str`), the values reports have always had.
macro_rules! serialize_as_str {
    ($($t:ty),*) => {$(
        impl Serialize for $t {
            fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
                serializer.serialize_str(self.as_str())
            }
        }
    )*};
}

serialize_as_str!(Fit, Method, MeshTool, SegmentMethod, Elementary);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::primitives::cuboid;
    use crate::mesh::Mesh;
    use crate::offset::offset;
    use crate::progress::Progress;
    use crate::solid::Solid;

    #[test]
    fn the_report_names_every_operation_step_and_bound() {
        let mesh = Mesh::new(cuboid([0.0; 3], [1.0; 3])).unwrap();
        let ops = [Operation::Close(0.25), Operation::Dilate(0.0)];
        let shape = crate::Shape::parse("cube", Fit::Inside, None).unwrap();
        let zonotopes = vec![Some(shape.zonotope(0.25).unwrap()), None];
        let options = OffsetOptions { method: Method::Dexel, ..OffsetOptions::new(0.125) };
        let progress = Progress::new();
        let result =
            offset(Solid::Mesh(&mesh), &ops, &|r| shape.zonotope(r), &options, &progress).unwrap();
        let bound = result.error_bound(&ops, &zonotopes, &|r| shape.ball_tolerance(r));
        let report = OffsetReport::new(
            &result,
            &ops,
            &zonotopes,
            shape.name(),
            Fit::Inside,
            &options,
            bound,
        );
        let json = serde_json::to_value(&report).unwrap();
        assert_eq!(json["shape"], "cube");
        assert_eq!(json["fit"], "inside");
        assert_eq!(json["method"], "dexel");
        assert_eq!(json["operations"][0]["op"], "close");
        assert_eq!(json["operations"][0]["radius"], 0.25);
        // The cube inside the ball of radius 0.25: half-edges 0.25 / sqrt(3).
        let h = 0.25 / 3f64.sqrt();
        assert_eq!(json["operations"][0]["generators"][0], serde_json::json!([h, 0.0, 0.0]));
        assert_eq!(json["operations"][1]["generators"], serde_json::json!([]));
        assert_eq!(json["operations"][1]["hausdorff_to_ball"], 0.0);
        // A closing by three generators: three dilations, then three erosions.
        let ops: Vec<&str> = report.chain.iter().map(|s| s.kind.as_str()).collect::<Vec<_>>();
        assert_eq!(ops, ["dilate", "dilate", "dilate", "erode", "erode", "erode"]);
        assert_eq!(json["chain"][5]["op"], "erode");
        assert_eq!(json["runs"][0]["method"], "dexel");
        assert_eq!(json["runs"][0]["segments"], 6);
        assert_eq!(json["mesh_tool"], serde_json::Value::Null);
        assert_eq!(json["error_bound"]["total"], bound.total);
        let mut keys: Vec<&str> = json.as_object().unwrap().keys().map(String::as_str).collect();
        keys.sort_unstable();
        let mut expected = [
            "shape",
            "fit",
            "operations",
            "chain",
            "resamplings",
            "unbalanced_rays",
            "method",
            "runs",
            "memory_estimate",
            "max_memory",
            "mesh_declined",
            "mesh_tool",
            "oversample",
            "error_bound",
            "warnings",
        ];
        expected.sort_unstable();
        assert_eq!(keys, expected);
    }
}
