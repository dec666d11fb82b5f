//! Reading a solid named on the command line: a mesh, a dexel grid from a `.dex` file, a
//! voxel file (`.npy`, `.nii`, `.nii.gz`, `.nrrd`), or a scene from a `.json` file.

use std::path::Path;

use anyhow::{bail, Context, Result};
use dexmorph::{Aabb, Affine, InsideReport, InsideRule, Mesh, VoxelMode, Voxels};
use dexmorph_io::{
    DexFile, DexMetadata, DexOperation, Format, LoadedMesh, ParsedScene, VoxelOptions,
};

use crate::output::Ui;

/// A mesh read from a file, validated, with what the reader found.
pub struct Model {
    /// The validated, welded mesh.
    pub mesh: Mesh,
    /// What the file reader reported (format, 3MF unit, objects).
    pub loaded: LoadedMeta,
    /// The inside rule's findings: which rule runs, what the repair found and did.
    pub inside: InsideReport,
}

/// The reader's findings besides the triangles.
pub struct LoadedMeta {
    /// Format name.
    pub format: String,
    /// The 3MF model unit, if any (coordinates are converted to millimetres).
    pub unit: Option<String>,
    /// Objects or build items read.
    pub objects: usize,
}

/// `--scale FACTOR`, taken by every command that reads a model.
#[derive(clap::Args, Clone, Copy, Debug, Default)]
pub struct Scale {
    /// Multiply the mesh's coordinates by FACTOR before anything else, to work in millimetres:
    /// 1000 for a model in metres, 25.4 for one in inches.
    #[arg(long, value_name = "FACTOR")]
    pub scale: Option<f64>,
}

impl Scale {
    /// Checks the factor is a positive finite number.
    pub fn check(&self) -> Result<()> {
        match self.scale {
            Some(f) if !(f > 0.0 && f.is_finite()) => {
                bail!("--scale {f} must be a positive finite factor")
            }
            _ => Ok(()),
        }
    }

    /// The operation a `.dex` file's history records for the scaling, if any.
    pub fn record(&self) -> Option<DexOperation> {
        self.scale.map(|f| DexOperation { op: "scale".into(), radius: f, generators: Vec::new() })
    }
}

/// How a mesh file becomes a solid: the inside rule and the welding tolerance, taken by every
/// command that reads a model.
#[derive(clap::Args, Clone, Copy, Debug, Default)]
pub struct InsideArgs {
    /// Meshes: which points the mesh bounds. `strict`: a positive winding count, an open or
    /// inconsistently oriented mesh is an error; `winding`: a generalized winding number of at
    /// least 1/2, after orientation repair; `auto`: strict for a closed, oriented mesh,
    /// otherwise repaired, then the winding rule where it stays open [default: auto].
    #[arg(long, value_name = "RULE", value_parser = parse_inside)]
    pub inside: Option<InsideRule>,
    /// Meshes: merge vertices closer than TOL (model units, before --scale) before anything
    /// else, for polygon soups [default: only vertices at one position].
    #[arg(long, value_name = "TOL")]
    pub weld: Option<f64>,
    /// The rule when `--inside` is not given (`None`: auto); `info` describes a mesh as the
    /// file has it.
    #[arg(skip)]
    pub default: Option<InsideRule>,
}

/// `--inside`: [`InsideRule`]'s names, its error as clap wants it.
fn parse_inside(s: &str) -> std::result::Result<InsideRule, String> {
    s.parse().map_err(|e: dexmorph::Error| e.to_string())
}

impl InsideArgs {
    /// Whether `--inside` or `--weld` is given.
    fn any(&self) -> bool {
        self.inside.is_some() || self.weld.is_some()
    }
}

/// How a voxel file becomes a solid: the options every command that reads a model takes.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct VoxelArgs {
    /// Voxel files: the samples at or above T are inside [default: the nonzero samples].
    #[arg(long, value_name = "T", allow_hyphen_values = true)]
    pub threshold: Option<f64>,
    /// Voxel files: the samples equal to L are inside (a segmentation's label).
    #[arg(long, value_name = "L", allow_hyphen_values = true)]
    pub label: Option<f64>,
    /// Voxel files: the voxel's sides along x, y and z (required for .npy; replaces the
    /// file's own).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3)]
    pub spacing: Option<[f64; 3]>,
    /// Voxel files: the centre of voxel (0, 0, 0) (required for .npy; replaces the file's
    /// own).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub origin: Option<[f64; 3]>,
    /// Voxel files: the union of the inside voxels' cubes, or the level set of the trilinear
    /// interpolant of the samples at the threshold.
    #[arg(long, value_name = "MODE", value_parser = ["cubes", "levelset"])]
    pub voxel_mode: Option<String>,
}

/// `X,Y,Z`: three finite numbers.
fn parse_vec3(s: &str) -> std::result::Result<[f64; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let numbers: Option<Vec<f64>> = parts.iter().map(|p| p.parse::<f64>().ok()).collect();
    match numbers.as_deref() {
        Some(&[x, y, z]) if [x, y, z].iter().all(|c| c.is_finite()) => Ok([x, y, z]),
        _ => Err(format!("'{s}' is not 3 finite numbers X,Y,Z")),
    }
}

impl VoxelArgs {
    /// Whether any voxel option is given.
    fn any(&self) -> bool {
        self.threshold.is_some()
            || self.label.is_some()
            || self.spacing.is_some()
            || self.origin.is_some()
            || self.voxel_mode.is_some()
    }

    /// The reader's options for the voxel file at `path`, checked: `--threshold` and
    /// `--label` exclude each other, spacings are positive, a `.npy` file needs `--spacing`
    /// and `--origin`.
    fn options(&self, path: &Path) -> Result<VoxelOptions> {
        let p = path.display();
        if self.threshold.is_some() && self.label.is_some() {
            bail!("{p}: --threshold and --label exclude each other: give one");
        }
        if let Some(s) = self.spacing.filter(|s| s.iter().any(|&c| c <= 0.0)) {
            bail!("{p}: --spacing {},{},{} must be 3 positive lengths", s[0], s[1], s[2]);
        }
        let npy = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("npy"));
        if npy && (self.spacing.is_none() || self.origin.is_none()) {
            bail!(
                "{p}: a .npy file holds no geometry: pass --spacing X,Y,Z (the voxel's sides) \
                 and --origin X,Y,Z (the centre of voxel 0,0,0)"
            );
        }
        let mode = match self.voxel_mode.as_deref() {
            Some("levelset") => VoxelMode::Levelset,
            _ => VoxelMode::Cubes,
        };
        Ok(VoxelOptions {
            threshold: self.threshold,
            label: self.label,
            spacing: self.spacing,
            origin: self.origin,
            mode,
        })
    }
}

/// Whether `path` names a voxel file by its extension: `.npy`, `.nii`, `.nii.gz` or
/// `.nrrd`, in any case.
pub fn is_voxel_file(path: &Path) -> bool {
    let name = path.to_string_lossy().to_ascii_lowercase();
    [".npy", ".nii", ".nii.gz", ".nrrd"].iter().any(|e| name.ends_with(e))
}

/// The voxel's sides of `voxels` along its index axes (the lengths of its affine's columns).
pub fn voxel_spacing(voxels: &Voxels) -> [f64; 3] {
    let affine = voxels.index_to_world();
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]].map(|e| {
        let c = affine.apply_linear(e);
        (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt()
    })
}

/// What a file named on the command line holds: a solid, or a mesh format without a triangle.
// One per file read: the size of the variants does not matter.
#[allow(clippy::large_enum_variant)]
pub enum Contents {
    /// A mesh with at least one triangle, or a grid.
    Solid(Solid),
    /// A mesh file that holds no triangle (what its reader found besides).
    NoTriangles(LoadedMeta),
}

/// Reads the mesh at `path`, multiplies its coordinates by `scale`, welds it by `inside.weld`
/// and makes it ready for its inside rule; a file that holds no triangle is told apart. Errors
/// name the file.
fn read_mesh_file(path: &Path, scale: Scale, inside: InsideArgs) -> Result<Contents> {
    scale.check()?;
    let LoadedMesh { mut buffer, format, unit, objects } =
        dexmorph_io::load_mesh(path).with_context(|| path.display().to_string())?;
    let loaded = LoadedMeta { format: format!("{format:?}"), unit, objects };
    if buffer.triangles.is_empty() {
        return Ok(Contents::NoTriangles(loaded));
    }
    if let Some(f) = scale.scale {
        buffer.vertices.iter_mut().flatten().for_each(|c| *c *= f);
    }
    let name = || path.display().to_string();
    let mesh = Mesh::new(buffer).with_context(name)?;
    // The tolerance is in the file's units.
    let weld = inside.weld.map(|t| t * scale.scale.unwrap_or(1.0));
    let rule = inside.inside.or(inside.default).unwrap_or_default();
    let (mesh, report) = mesh.with_inside_rule(rule, weld).with_context(name)?;
    Ok(Contents::Solid(Solid::Mesh(Model { mesh, loaded, inside: report })))
}

/// Reads and validates a mesh held in memory (the built-in models).
pub fn from_bytes(bytes: &[u8], format: dexmorph_io::Format) -> Result<Mesh> {
    let loaded = dexmorph_io::read_mesh(bytes, format)?;
    Ok(Mesh::new(loaded.buffer)?)
}

/// A solid named on the command line: a mesh, a dexel grid from a `.dex` file, or a scene.
pub enum Solid {
    /// A mesh file, read and validated.
    Mesh(Model),
    /// A `.dex` file: the grid and its metadata.
    Grid(DexFile),
    /// A scene file (`.json`), its leaves read.
    Scene(ParsedScene),
    /// A voxel file, read with the voxel options (and scaled by `--scale`).
    Voxels(Voxels),
}

impl Solid {
    /// The core's view of it, to sample or offset.
    pub fn core(&self) -> dexmorph::Solid<'_> {
        match self {
            Solid::Mesh(model) => dexmorph::Solid::Mesh(&model.mesh),
            Solid::Grid(file) => dexmorph::Solid::Grid(&file.grid),
            Solid::Scene(parsed) => dexmorph::Solid::Scene(&parsed.scene, parsed.root),
            Solid::Voxels(voxels) => dexmorph::Solid::Voxels(voxels),
        }
    }

    /// The ray spacing a command whose resolution is optional uses when none is given: a
    /// voxel file's smallest voxel side (`None` for the other solids).
    pub fn default_resolution(&self) -> Option<f64> {
        match self {
            Solid::Voxels(voxels) => {
                Some(voxel_spacing(voxels).into_iter().fold(f64::MAX, f64::min))
            }
            Solid::Mesh(_) | Solid::Grid(_) | Solid::Scene(_) => None,
        }
    }

    /// [`warn_about_units`] for a mesh, a voxel file or a scene (its bounding box); a grid
    /// keeps the lengths it was sampled in.
    pub fn warn_about_units(&self, ui: &Ui, path: &Path, spacing: Option<[f64; 3]>) {
        match self {
            Solid::Mesh(model) => {
                warn_about_units(ui, path, &model.mesh.bbox(), spacing, Rescale::Option)
            }
            Solid::Scene(parsed) => {
                let bbox = parsed.scene.bbox(parsed.root);
                warn_about_units(ui, path, &bbox, spacing, Rescale::SceneNode)
            }
            Solid::Voxels(voxels) => {
                warn_about_units(ui, path, &voxels.bbox(), spacing, Rescale::Option)
            }
            Solid::Grid(_) => {}
        }
    }

    /// A mesh's inside rule and repair, as the `inside` key of a JSON report (`None` for the
    /// other solids).
    pub fn inside_json(&self) -> Option<serde_json::Value> {
        match self {
            Solid::Mesh(model) => serde_json::to_value(&model.inside).ok(),
            Solid::Grid(_) | Solid::Scene(_) | Solid::Voxels(_) => None,
        }
    }

    /// The triangles a mesh's validation dropped as degenerate (0 for a grid or a scene).
    pub fn dropped_triangles(&self) -> usize {
        match self {
            Solid::Mesh(model) => model.mesh.dropped_triangles(),
            Solid::Grid(_) | Solid::Scene(_) | Solid::Voxels(_) => 0,
        }
    }
}

/// Reads the file at `path`: a scene by its extension `.json` (in any case); a voxel file by
/// its extension (`.npy`, `.nii`, `.nii.gz`, `.nrrd`), read with `voxels`; a `.dex` grid by
/// its extension or, when the extension is no mesh format, by its signature; otherwise a mesh,
/// its coordinates multiplied by `scale` (which a grid and a scene refuse), or a mesh file
/// without triangles. Errors name the file (and a scene's node); the voxel options are an
/// error for any other file.
pub fn read(path: &Path, scale: Scale, voxels: &VoxelArgs, inside: InsideArgs) -> Result<Contents> {
    let meshes_only = || {
        if inside.any() {
            bail!(
                "{}: --inside and --weld apply to mesh files (a scene's mesh leaves take \
                 \"inside\" and \"weld\")",
                path.display()
            );
        }
        Ok(())
    };
    if is_voxel_file(path) {
        meshes_only()?;
        scale.check()?;
        let options = voxels.options(path)?;
        let read =
            dexmorph_io::read_voxels(path, &options).with_context(|| path.display().to_string())?;
        let read = match scale.scale {
            Some(f) => read.mapped(&Affine::scale([f; 3])),
            None => read,
        };
        return Ok(Contents::Solid(Solid::Voxels(read)));
    }
    if voxels.any() {
        bail!(
            "{}: --threshold, --label, --spacing, --origin and --voxel-mode apply to voxel files \
             (.npy, .nii, .nii.gz, .nrrd)",
            path.display()
        );
    }
    if dexmorph_io::is_scene(path) {
        meshes_only()?;
        if scale.scale.is_some() {
            bail!(
                "{}: --scale applies to meshes; scale the parts of a scene with a transform                  node",
                path.display()
            );
        }
        return Ok(Contents::Solid(Solid::Scene(dexmorph_io::read_scene(path)?)));
    }
    if !is_dex(path)? {
        return read_mesh_file(path, scale, inside);
    }
    meshes_only()?;
    if scale.scale.is_some() {
        bail!(
            "{}: --scale applies to meshes; a .dex grid keeps the lengths it was sampled in",
            path.display()
        );
    }
    let file = dexmorph_io::load_dex(path).with_context(|| path.display().to_string())?;
    Ok(Contents::Solid(Solid::Grid(file)))
}

/// Reads the solid at `path` (see [`read`]); a mesh file without triangles is an error.
pub fn load_solid(
    path: &Path,
    scale: Scale,
    voxels: &VoxelArgs,
    inside: InsideArgs,
) -> Result<Solid> {
    match read(path, scale, voxels, inside)? {
        Contents::Solid(solid) => Ok(solid),
        Contents::NoTriangles(_) => {
            Err(anyhow::Error::new(dexmorph::Error::InvalidMesh("no triangles".into()))
                .context(path.display().to_string()))
        }
    }
}

/// Whether the file at `path` is read as a `.dex` grid: by its extension (in any case) or,
/// when the extension is no mesh format, by its signature (an error when it has neither).
fn is_dex(path: &Path) -> Result<bool> {
    let extension = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
    Ok(match extension.as_deref() {
        Some("dex") => true,
        _ if Format::from_path(path).is_some() => false,
        _ => {
            if !starts_with_dex_signature(path)? {
                bail!(
                    "{}: unknown format {} (expected .stl, .obj, .ply, .3mf, .dex, a voxel \
                     file .npy, .nii, .nii.gz or .nrrd, or a .json scene)",
                    path.display(),
                    extension.map_or("(no extension)".into(), |e| format!("'.{e}'"))
                );
            }
            true
        }
    })
}

fn starts_with_dex_signature(path: &Path) -> Result<bool> {
    use std::io::Read;
    let mut start = Vec::with_capacity(8);
    std::fs::File::open(path)
        .and_then(|file| file.take(8).read_to_end(&mut start))
        .with_context(|| format!("cannot read {}", path.display()))?;
    Ok(dexmorph_io::is_dex(&start))
}

/// The last component of `path`, as a file's metadata names its input.
pub fn file_name(path: &Path) -> String {
    path.file_name().unwrap_or(path.as_os_str()).to_string_lossy().into_owned()
}

/// The metadata a grid made from `solid` (read from `path`, scaled by `scale`) starts with:
/// this tool, the source and units of the input, the scaling, for a scene its document, and
/// for a grid the scene and the operations it had already been through.
pub fn metadata_of(path: &Path, solid: &Solid, scale: Scale) -> DexMetadata {
    let tool = format!("dexmorph {}", env!("CARGO_PKG_VERSION"));
    match solid {
        Solid::Mesh(model) => DexMetadata {
            tool,
            source: Some(file_name(path)),
            // 3MF coordinates are converted to millimetres; other formats name no unit.
            units: model.loaded.unit.as_ref().map(|_| "millimeter".into()),
            operations: scale.record().into_iter().collect(),
            ..DexMetadata::default()
        },
        Solid::Grid(file) => DexMetadata {
            tool,
            source: file.metadata.source.clone().or_else(|| Some(file_name(path))),
            units: file.metadata.units.clone(),
            scene: file.metadata.scene.clone(),
            operations: file.metadata.operations.clone(),
            parameters: serde_json::Map::new(),
        },
        Solid::Scene(parsed) => DexMetadata {
            tool,
            source: Some(file_name(path)),
            scene: Some(parsed.text.clone()),
            ..DexMetadata::default()
        },
        Solid::Voxels(_) => DexMetadata {
            tool,
            source: Some(file_name(path)),
            operations: scale.record().into_iter().collect(),
            ..DexMetadata::default()
        },
    }
}

/// Fewer samples than this across a model suggest its units are not millimetres.
const FEW_SAMPLES: f64 = 8.0;

/// The largest extent believable of a part in millimetres (5 m).
const LARGEST_EXTENT: f64 = 5000.0;

/// How a model's units are changed: `--scale` for a mesh file, a transform node in a scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rescale {
    /// `--scale FACTOR` on the command line.
    Option,
    /// A transform node with a `scale` in the scene.
    SceneNode,
}

/// Warns (through `ui`) when the size of a model (its bounding box `bbox`) suggests that its
/// units are not millimetres: fewer than 8 samples across it at `spacing` (the sample spacing
/// along x, y and z, when the command samples it), or more than 5 m across; the warning says
/// how to rescale it.
pub fn warn_about_units(
    ui: &Ui,
    path: &Path,
    bbox: &Aabb,
    spacing: Option<[f64; 3]>,
    rescale: Rescale,
) {
    if bbox.is_empty() {
        return;
    }
    let extent = [0, 1, 2].map(|k| bbox.max[k] - bbox.min[k]);
    let largest = extent.iter().fold(0.0f64, |a, &e| a.max(e));
    let samples = spacing.map(|s| (0..3).map(|k| extent[k] / s[k]).fold(0.0f64, f64::max));
    let size = format!(
        "{}: the model is {} x {} x {} units across",
        path.display(),
        short(extent[0]),
        short(extent[1]),
        short(extent[2])
    );
    let (up, down) = match rescale {
        Rescale::Option => (
            "pass --scale 1000 (metres) or --scale 25.4 (inches)",
            "pass --scale with their size in millimetres (--scale 0.001 for micrometres)",
        ),
        Rescale::SceneNode => (
            "put the scene in a transform node with \"scale\": 1000 (metres) or 25.4 (inches)",
            "put the scene in a transform node with their size in millimetres as \"scale\" \
             (0.001 for micrometres)",
        ),
    };
    if let Some(samples) = samples.filter(|&n| n < FEW_SAMPLES) {
        ui.warn(format!(
            "{size}, {} samples at most: if its units are not millimetres, {up}",
            short(samples)
        ));
    } else if largest > LARGEST_EXTENT {
        ui.warn(format!(
            "{size}, more than 5 m if they are millimetres: if they are smaller, {down}"
        ));
    }
}

/// `x` to four decimals at most, without trailing zeros: `0.1`, `12.5`, `3`.
fn short(x: f64) -> String {
    let text = crate::output::fixed(x, 4);
    let text =
        if text.contains('.') { text.trim_end_matches('0').trim_end_matches('.') } else { &text };
    text.to_owned()
}
