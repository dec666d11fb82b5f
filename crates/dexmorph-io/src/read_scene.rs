//! Scene files: one JSON document of CSG and morphology nodes over meshes, dexel grids, voxel
//! files and implicit solids (expressions, primitives, TPMS), read
//! into a [`dexmorph::Scene`] through its constructors. The format is specified in
//! `docs/scene-format.md`, with a JSON Schema beside it (`docs/scene.schema.json`).
//!
//! A node is an object whose first key names its kind; its other keys are the kind's
//! parameters, and any other key is an error. Every error is one line naming the node by its
//! path (`/difference/1/transform: rotate needs 3 numbers ...`). A file that several leaves
//! name is read once, so those leaves share one `Arc`. Documents of any depth parse: the
//! parser and the builder grow their stack on the heap as they go deeper, and the document
//! tree is taken apart without recursion.

use std::collections::HashMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use dexmorph::offset::Operation;
use dexmorph::{
    Aabb, Affine, DexelGrid, Fit, Implicit, InsideRule, Mesh, NodeId, Primitive, Scene, SetKind,
    Shape, Tpms, VoxelMode, Voxels,
};
use serde::de::{self, Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};

use crate::error::IoError;
use crate::VoxelOptions;

/// A leaf of a scene held by the caller: a mesh, a dexel grid, or a voxel solid.
#[derive(Debug, Clone)]
pub enum SceneLeaf {
    /// A validated mesh.
    Mesh(Arc<Mesh>),
    /// A dexel grid (from a `.dex` file).
    Grid(Arc<DexelGrid>),
    /// A voxel solid (from a voxel file, or made from an array).
    Voxels(Arc<Voxels>),
}

/// A scene read from its JSON document.
#[derive(Debug)]
pub struct ParsedScene {
    /// The tree, every leaf read.
    pub scene: Scene,
    /// The node the document is.
    pub root: NodeId,
    /// The document without the whitespace between its tokens (keys, order, numbers and
    /// paths as written), for the history of a `.dex` file made from it.
    pub text: String,
}

/// Whether `path` names a scene file: by its extension, `.json` in any case.
pub fn is_scene(path: &Path) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json"))
}

/// Reads the scene file at `path`; the files its leaves name are relative to its folder.
/// Errors name the file and, past the JSON syntax, the node.
pub fn read_scene(path: &Path) -> Result<ParsedScene, IoError> {
    let text = std::fs::read_to_string(path)
        .map_err(|source| IoError::Read { path: path.to_path_buf(), source })?;
    let base = path.parent().unwrap_or(Path::new(""));
    parse_scene(&text, base, &|_| None).map_err(|e| match e {
        IoError::Scene { file: None, node, message, os_error } => {
            IoError::Scene { file: Some(path.to_path_buf()), node, message, os_error }
        }
        e => e,
    })
}

/// Parses the scene document `text` and reads its leaves: each leaf's reference (the string
/// value of its `mesh`, `grid` or `voxels` key) is first offered to `given`, and when that answers `None`
/// it is read as a file relative to `base`. Each reference is offered, and each file read,
/// once. Errors ([`IoError::Scene`]) name the node by its path.
pub fn parse_scene(
    text: &str,
    base: &Path,
    given: &dyn Fn(&str) -> Option<SceneLeaf>,
) -> Result<ParsedScene, IoError> {
    let document = parse_json(text)?;
    let mut builder = Builder {
        scene: Scene::new(),
        base,
        given,
        offered: HashMap::new(),
        files: HashMap::new(),
        volumes: HashMap::new(),
        path: Vec::new(),
    };
    let root = builder.node(&document).map_err(|Failure { node, message, os_error }| {
        IoError::Scene { file: None, node, message, os_error }
    })?;
    Ok(ParsedScene { scene: builder.scene, root, text: compact(text) })
}

/// The JSON document `text`, whatever its depth.
fn parse_json(text: &str) -> Result<Json, IoError> {
    let syntax = |e: serde_json::Error| IoError::Scene {
        file: None,
        node: String::new(),
        message: format!("invalid JSON: {e}"),
        os_error: None,
    };
    let mut json = serde_json::Deserializer::from_str(text);
    json.disable_recursion_limit();
    let document =
        Json::deserialize(serde_stacker::Deserializer::new(&mut json)).map_err(syntax)?;
    json.end().map_err(syntax)?;
    Ok(document)
}

/// `text` (valid JSON) without the whitespace between its tokens.
fn compact(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let (mut in_string, mut escaped) = (false, false);
    for c in text.chars() {
        if in_string {
            out.push(c);
            if escaped {
                escaped = false;
            } else if c == '\\' {
                escaped = true;
            } else if c == '"' {
                in_string = false;
            }
        } else if !matches!(c, ' ' | '\t' | '\n' | '\r') {
            in_string = c == '"';
            out.push(c);
        }
    }
    out
}

/// A JSON value whose objects keep their keys in order, duplicates included (the builder
/// refuses them with the node's path), and which is dropped without recursion.
#[derive(Debug)]
enum Json {
    Null,
    Bool(bool),
    Number(f64),
    String(String),
    Array(Vec<Json>),
    Object(Vec<(String, Json)>),
}

impl Drop for Json {
    /// Takes the tree apart with a list instead of the stack: a document nested 10,000 deep
    /// would otherwise be dropped 10,000 calls deep.
    fn drop(&mut self) {
        fn take_children(value: &mut Json, into: &mut Vec<Json>) {
            match value {
                Json::Array(items) => into.append(items),
                Json::Object(entries) => into.extend(entries.drain(..).map(|(_, v)| v)),
                _ => {}
            }
        }
        let mut pending = Vec::new();
        take_children(self, &mut pending);
        while let Some(mut value) = pending.pop() {
            take_children(&mut value, &mut pending);
        }
    }
}

impl Json {
    /// What a message calls a value of this type.
    fn type_name(&self) -> &'static str {
        match self {
            Json::Null => "null",
            Json::Bool(_) => "a boolean",
            Json::Number(_) => "a number",
            Json::String(_) => "a string",
            Json::Array(_) => "an array",
            Json::Object(_) => "an object",
        }
    }

    fn as_number(&self) -> Option<f64> {
        match self {
            Json::Number(x) => Some(*x),
            _ => None,
        }
    }

    /// `n` numbers.
    fn as_numbers(&self, n: usize) -> Option<Vec<f64>> {
        match self {
            Json::Array(items) if items.len() == n => items.iter().map(Json::as_number).collect(),
            _ => None,
        }
    }

    fn as_vec3(&self) -> Option<[f64; 3]> {
        self.as_numbers(3).map(|v| [v[0], v[1], v[2]])
    }
}

impl<'de> Deserialize<'de> for Json {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Json, D::Error> {
        deserializer.deserialize_any(JsonVisitor)
    }
}

struct JsonVisitor;

impl<'de> Visitor<'de> for JsonVisitor {
    type Value = Json;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a JSON value")
    }

    fn visit_unit<E: de::Error>(self) -> Result<Json, E> {
        Ok(Json::Null)
    }

    fn visit_bool<E: de::Error>(self, b: bool) -> Result<Json, E> {
        Ok(Json::Bool(b))
    }

    fn visit_i64<E: de::Error>(self, x: i64) -> Result<Json, E> {
        Ok(Json::Number(x as f64))
    }

    fn visit_u64<E: de::Error>(self, x: u64) -> Result<Json, E> {
        Ok(Json::Number(x as f64))
    }

    fn visit_f64<E: de::Error>(self, x: f64) -> Result<Json, E> {
        Ok(Json::Number(x))
    }

    fn visit_str<E: de::Error>(self, s: &str) -> Result<Json, E> {
        Ok(Json::String(s.to_owned()))
    }

    fn visit_string<E: de::Error>(self, s: String) -> Result<Json, E> {
        Ok(Json::String(s))
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Json, A::Error> {
        let mut items = Vec::new();
        while let Some(item) = seq.next_element()? {
            items.push(item);
        }
        Ok(Json::Array(items))
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Json, A::Error> {
        let mut entries = Vec::new();
        while let Some(entry) = map.next_entry::<String, Json>()? {
            entries.push(entry);
        }
        Ok(Json::Object(entries))
    }
}

/// The kinds of node, by the name of their first key.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Mesh,
    Grid,
    Set(SetKind),
    Complement,
    Transform,
    Morphology(Morph),
    Shell,
    Sheet,
    Voxels,
    Implicit,
    Primitive(Form),
    Tpms(Tpms),
}

/// The primitives, by their kind names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Form {
    Sphere,
    Box,
    RoundedBox,
    Cylinder,
    Cone,
    Torus,
}

/// The four morphology nodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Morph {
    Dilate,
    Erode,
    Open,
    Close,
}

const KINDS: [&str; 25] = [
    "mesh",
    "grid",
    "union",
    "intersection",
    "difference",
    "complement",
    "transform",
    "dilate",
    "erode",
    "open",
    "close",
    "shell",
    "sheet",
    "voxels",
    "implicit",
    "sphere",
    "box",
    "rounded-box",
    "cylinder",
    "cone",
    "torus",
    "gyroid",
    "schwarz-p",
    "schwarz-d",
    "lidinoid",
];

impl Kind {
    fn of(name: &str) -> Option<Kind> {
        Some(match name {
            "mesh" => Kind::Mesh,
            "grid" => Kind::Grid,
            "union" => Kind::Set(SetKind::Union),
            "intersection" => Kind::Set(SetKind::Intersection),
            "difference" => Kind::Set(SetKind::Difference),
            "complement" => Kind::Complement,
            "transform" => Kind::Transform,
            "dilate" => Kind::Morphology(Morph::Dilate),
            "erode" => Kind::Morphology(Morph::Erode),
            "open" => Kind::Morphology(Morph::Open),
            "close" => Kind::Morphology(Morph::Close),
            "shell" => Kind::Shell,
            "sheet" => Kind::Sheet,
            "voxels" => Kind::Voxels,
            "implicit" => Kind::Implicit,
            "sphere" => Kind::Primitive(Form::Sphere),
            "box" => Kind::Primitive(Form::Box),
            "rounded-box" => Kind::Primitive(Form::RoundedBox),
            "cylinder" => Kind::Primitive(Form::Cylinder),
            "cone" => Kind::Primitive(Form::Cone),
            "torus" => Kind::Primitive(Form::Torus),
            "gyroid" => Kind::Tpms(Tpms::Gyroid),
            "schwarz-p" => Kind::Tpms(Tpms::SchwarzP),
            "schwarz-d" => Kind::Tpms(Tpms::SchwarzD),
            "lidinoid" => Kind::Tpms(Tpms::Lidinoid),
            _ => return None,
        })
    }

    /// The parameters the kind takes besides its first key.
    fn parameters(self) -> &'static [&'static str] {
        match self {
            Kind::Mesh => &["inside", "weld"],
            Kind::Grid | Kind::Set(_) => &[],
            Kind::Complement => &["box"],
            Kind::Transform => &["scale", "rotate", "translate", "matrix"],
            Kind::Morphology(_) => &["radius", "shape", "fit", "tolerance"],
            Kind::Shell | Kind::Sheet => &["thickness", "shape", "fit", "tolerance"],
            Kind::Voxels => &["threshold", "label", "spacing", "origin", "mode"],
            Kind::Implicit => &["box"],
            Kind::Primitive(Form::Sphere) => &["center"],
            Kind::Primitive(Form::Box) => &[],
            Kind::Primitive(Form::RoundedBox) => &["radius"],
            Kind::Primitive(Form::Cylinder) => &["base", "top"],
            Kind::Primitive(Form::Cone) => &["base", "apex"],
            Kind::Primitive(Form::Torus) => &["minor", "center", "axis"],
            Kind::Tpms(_) => &["box", "rotate", "level"],
        }
    }
}

/// What a leaf's file is read as.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Leaf {
    Mesh,
    Grid,
}

/// A node's failure: its path, what is wrong there, and the operating system's error number
/// when a leaf's file could not be read.
struct Failure {
    node: String,
    message: String,
    os_error: Option<i32>,
}

/// One step of a node path: a kind (`transform`) or an index in an array.
enum Step<'a> {
    Kind(&'a str),
    Index(usize),
}

/// The stack of the builder grows on the heap past this much left...
const RED_ZONE: usize = 64 * 1024;
/// ...by segments of this size.
const STACK_SEGMENT: usize = 1024 * 1024;

/// Builds the scene node by node, depth first.
struct Builder<'a> {
    scene: Scene,
    base: &'a Path,
    given: &'a dyn Fn(&str) -> Option<SceneLeaf>,
    /// What `given` answered, by reference.
    offered: HashMap<String, Option<SceneLeaf>>,
    /// The files read, by kind and path.
    files: HashMap<(Leaf, PathBuf, InsideRule, Option<u64>), SceneLeaf>,
    /// The voxel files read, by path and the options they were read with.
    volumes: HashMap<(PathBuf, String), Arc<Voxels>>,
    /// The path of the node being built.
    path: Vec<Step<'a>>,
}

/// The parameters of a node, by name, each found once.
struct Parameters<'a> {
    entries: &'a [(String, Json)],
}

impl<'a> Parameters<'a> {
    fn get(&self, key: &str) -> Option<&'a Json> {
        self.entries.iter().find(|(k, _)| k == key).map(|(_, v)| v)
    }
}

impl<'a> Builder<'a> {
    /// The path of the node being built, `/` for the root before its kind is known.
    fn node_path(&self) -> String {
        if self.path.is_empty() {
            return "/".into();
        }
        let mut text = String::new();
        for step in &self.path {
            match step {
                Step::Kind(kind) => text.push_str(&format!("/{kind}")),
                Step::Index(k) => text.push_str(&format!("/{k}")),
            }
        }
        text
    }

    fn fail(&self, message: impl Into<String>) -> Failure {
        Failure { node: self.node_path(), message: message.into(), os_error: None }
    }

    /// A leaf file's read error at this node, with its error number.
    fn unreadable(&self, e: IoError, path: &Path) -> Failure {
        let os_error = match &e {
            IoError::Read { source, .. } | IoError::DexRead(source) => source.raw_os_error(),
            _ => None,
        };
        let message = match e {
            IoError::Read { .. } => e.to_string(),
            e => format!("{}: {e}", path.display()),
        };
        Failure { os_error, ..self.fail(message) }
    }

    /// A core constructor's error at this node: its message without the kind prefix.
    fn core(&self, e: dexmorph::Error) -> Failure {
        match e {
            dexmorph::Error::InvalidParameter(message) => self.fail(message),
            e => self.fail(e.to_string()),
        }
    }

    /// The node `value`, whose path so far is `self.path`.
    fn node(&mut self, value: &'a Json) -> Result<NodeId, Failure> {
        stacker::maybe_grow(RED_ZONE, STACK_SEGMENT, || self.node_here(value))
    }

    fn node_here(&mut self, value: &'a Json) -> Result<NodeId, Failure> {
        let entries = match value {
            Json::Object(entries) => entries,
            other => {
                return Err(self.fail(format!(
                    "a node is a JSON object whose first key names its kind, not {}",
                    other.type_name()
                )))
            }
        };
        let Some(((name, child), rest)) = entries.split_first() else {
            return Err(self.fail(format!(
                "an empty object is no node: its first key names its kind ({})",
                KINDS.join(", ")
            )));
        };
        let Some(kind) = Kind::of(name) else {
            let named = entries.iter().find(|(k, _)| Kind::of(k).is_some());
            return Err(self.fail(match named {
                Some((k, _)) => format!(
                    "the first key '{name}' is no kind: a node's first key names its kind \
                     ('{k}' here comes later)"
                ),
                None => format!("unknown kind '{name}' (expected {})", KINDS.join(", ")),
            }));
        };
        self.path.push(Step::Kind(name));
        let id = self.node_of_kind(kind, name, child, rest)?;
        self.path.pop();
        Ok(id)
    }

    fn node_of_kind(
        &mut self,
        kind: Kind,
        name: &str,
        child: &'a Json,
        rest: &'a [(String, Json)],
    ) -> Result<NodeId, Failure> {
        let allowed = kind.parameters();
        for (k, (key, _)) in rest.iter().enumerate() {
            if key == name || rest[..k].iter().any(|(seen, _)| seen == key) {
                return Err(self.fail(format!("the key '{key}' appears twice")));
            }
            if !allowed.contains(&key.as_str()) {
                let takes = match allowed {
                    [] => "no parameter".to_string(),
                    keys => keys.join(", "),
                };
                return Err(self.fail(format!("unknown key '{key}' ({name} takes {takes})")));
            }
        }
        let parameters = Parameters { entries: rest };
        match kind {
            Kind::Mesh => {
                let rule = match parameters.get("inside") {
                    None => InsideRule::Auto,
                    Some(Json::String(s)) => s.parse().map_err(|e| self.core(e))?,
                    Some(other) => {
                        return Err(self.fail(format!(
                            "inside must be \"auto\", \"strict\" or \"winding\", not {}",
                            describe(other)
                        )))
                    }
                };
                let weld = self.optional_number(&parameters, "weld")?;
                if let Some(w) = weld.filter(|w| !(*w > 0.0 && w.is_finite())) {
                    return Err(self.fail(format!("weld {w} must be a positive length")));
                }
                self.leaf(Leaf::Mesh, name, child, (rule, weld))
            }
            Kind::Grid => self.leaf(Leaf::Grid, name, child, (InsideRule::Auto, None)),
            Kind::Set(set) => {
                let items = match child {
                    Json::Array(items) if !items.is_empty() => items,
                    other => {
                        return Err(self.fail(format!(
                            "{name} needs a non-empty array of nodes, not {}",
                            describe(other)
                        )))
                    }
                };
                let mut children = Vec::with_capacity(items.len());
                for (k, item) in items.iter().enumerate() {
                    self.path.push(Step::Index(k));
                    children.push(self.node(item)?);
                    self.path.pop();
                }
                self.scene.set(set, children).map_err(|e| self.core(e))
            }
            Kind::Complement => {
                let within = self.complement_box(&parameters)?;
                let child = self.node(child)?;
                self.scene.complement(child, within).map_err(|e| self.core(e))
            }
            Kind::Transform => {
                let affine = self.transform(&parameters)?;
                let child = self.node(child)?;
                self.scene.transform(child, affine).map_err(|e| self.core(e))
            }
            Kind::Morphology(morph) => {
                let radius = self.required_number(&parameters, "radius")?;
                let shape = self.shape(&parameters, Fit::Best)?;
                let operation = match morph {
                    Morph::Dilate => Operation::Dilate(radius),
                    Morph::Erode => Operation::Erode(radius),
                    Morph::Open => Operation::Open(radius),
                    Morph::Close => Operation::Close(radius),
                };
                let child = self.node(child)?;
                self.scene.morphology(child, operation, shape).map_err(|e| self.core(e))
            }
            Kind::Shell | Kind::Sheet => {
                let thickness = self.required_number(&parameters, "thickness")?;
                let fit = if kind == Kind::Sheet { Fit::Outside } else { Fit::Best };
                let shape = self.shape(&parameters, fit)?;
                let child = self.node(child)?;
                let made = if kind == Kind::Sheet {
                    self.scene.sheet(child, thickness, shape)
                } else {
                    self.scene.shell(child, thickness, shape)
                };
                made.map_err(|e| self.core(e))
            }
            Kind::Voxels => self.voxels(child, &parameters),
            Kind::Implicit => {
                let text = match child {
                    Json::String(text) => text,
                    other => {
                        return Err(self.fail(format!(
                            "implicit needs an expression in x, y and z as a string, not {}",
                            describe(other)
                        )))
                    }
                };
                let bbox = self.bounds(&parameters, "an implicit")?;
                let implicit = Implicit::expression(text, bbox).map_err(|e| self.core(e))?;
                Ok(self.scene.implicit(Arc::new(implicit)))
            }
            Kind::Primitive(form) => {
                let primitive = self.primitive(form, name, child, &parameters)?;
                let implicit = Implicit::primitive(primitive).map_err(|e| self.core(e))?;
                Ok(self.scene.implicit(Arc::new(implicit)))
            }
            Kind::Tpms(family) => {
                let period = child.as_number().ok_or_else(|| {
                    self.fail(format!(
                        "{name} needs its period as a number, not {}",
                        describe(child)
                    ))
                })?;
                let bbox = self.bounds(&parameters, &format!("a {name}"))?;
                let rotate = self.optional_vec3(&parameters, "rotate")?.unwrap_or([0.0; 3]);
                let level = self.optional_number(&parameters, "level")?.unwrap_or(0.0);
                let implicit = Implicit::tpms(family, period, rotate, level, bbox)
                    .map_err(|e| self.core(e))?;
                Ok(self.scene.implicit(Arc::new(implicit)))
            }
        }
    }

    /// The `box` an implicit solid (`what`) is bounded by: required.
    fn bounds(&self, parameters: &Parameters, what: &str) -> Result<Aabb, Failure> {
        let value = parameters.get("box").ok_or_else(|| {
            self.fail(format!(
                "box is required: {what} needs a box [[x0, y0, z0], [x1, y1, z1]] to bound it"
            ))
        })?;
        self.corners("box", value)
    }

    /// Two corners of 3 numbers, the value of `key`.
    fn corners(&self, key: &str, value: &Json) -> Result<Aabb, Failure> {
        let corners = match value {
            Json::Array(c) if c.len() == 2 => c[0].as_vec3().zip(c[1].as_vec3()),
            _ => None,
        };
        let (min, max) = corners.ok_or_else(|| {
            self.fail(format!("{key} needs 2 corners of 3 numbers, not {}", describe(value)))
        })?;
        Ok(Aabb { min, max })
    }

    fn optional_number(&self, parameters: &Parameters, key: &str) -> Result<Option<f64>, Failure> {
        parameters
            .get(key)
            .map(|value| {
                value.as_number().ok_or_else(|| {
                    self.fail(format!("{key} must be a number, not {}", describe(value)))
                })
            })
            .transpose()
    }

    fn optional_vec3(
        &self,
        parameters: &Parameters,
        key: &str,
    ) -> Result<Option<[f64; 3]>, Failure> {
        parameters
            .get(key)
            .map(|value| {
                value.as_vec3().ok_or_else(|| {
                    self.fail(format!("{key} needs 3 numbers, not {}", describe(value)))
                })
            })
            .transpose()
    }

    fn required_vec3(&self, parameters: &Parameters, key: &str) -> Result<[f64; 3], Failure> {
        self.optional_vec3(parameters, key)?.ok_or_else(|| self.fail(format!("{key} is required")))
    }

    /// The primitive `name`: its kind's value (a radius, or the box's corners) and its
    /// parameters.
    fn primitive(
        &self,
        form: Form,
        name: &str,
        value: &Json,
        parameters: &Parameters,
    ) -> Result<Primitive, Failure> {
        let length = |what: &str| {
            value.as_number().ok_or_else(|| {
                self.fail(format!("{name} needs its {what} as a number, not {}", describe(value)))
            })
        };
        Ok(match form {
            Form::Sphere => Primitive::Sphere {
                center: self.optional_vec3(parameters, "center")?.unwrap_or([0.0; 3]),
                radius: length("radius")?,
            },
            Form::Box => {
                let b = self.corners(name, value)?;
                Primitive::Box { min: b.min, max: b.max }
            }
            Form::RoundedBox => {
                let b = self.corners(name, value)?;
                let radius = self.required_number(parameters, "radius")?;
                Primitive::RoundedBox { min: b.min, max: b.max, radius }
            }
            Form::Cylinder => Primitive::Cylinder {
                base: self.required_vec3(parameters, "base")?,
                top: self.required_vec3(parameters, "top")?,
                radius: length("radius")?,
            },
            Form::Cone => Primitive::Cone {
                base: self.required_vec3(parameters, "base")?,
                apex: self.required_vec3(parameters, "apex")?,
                radius: length("base radius")?,
            },
            Form::Torus => Primitive::Torus {
                center: self.optional_vec3(parameters, "center")?.unwrap_or([0.0; 3]),
                axis: self.optional_vec3(parameters, "axis")?.unwrap_or([0.0, 0.0, 1.0]),
                major: length("major radius")?,
                minor: self.required_number(parameters, "minor")?,
            },
        })
    }

    /// A `voxels` leaf: what `given` offers for its reference (which then takes no option),
    /// else the file read with its options, once per file and options.
    fn voxels(&mut self, value: &Json, parameters: &Parameters) -> Result<NodeId, Failure> {
        let reference = match value {
            Json::String(s) if !s.is_empty() => s,
            other => {
                return Err(self.fail(format!("voxels needs a file path, not {}", describe(other))))
            }
        };
        let options = self.voxel_options(parameters)?;
        if let Some(leaf) = self.offer(reference) {
            let SceneLeaf::Voxels(voxels) = leaf else {
                return Err(self.misnamed(reference, &leaf));
            };
            if !parameters.entries.is_empty() {
                return Err(self.fail(format!(
                    "'{reference}' is a voxel solid made already: threshold, label, spacing, \
                     origin and mode apply to a file"
                )));
            }
            return Ok(self.scene.voxels(voxels));
        }
        let npy = reference.to_ascii_lowercase().ends_with(".npy");
        if npy && (options.spacing.is_none() || options.origin.is_none()) {
            return Err(self.fail(
                "a .npy file holds no geometry: spacing (the voxel's sides) and origin (the \
                 centre of voxel (0, 0, 0)) are required",
            ));
        }
        let path = self.base.join(reference);
        if let Err(source) = std::fs::metadata(&path) {
            let e = IoError::Read { path: path.clone(), source };
            return Err(self.unreadable(e, &path));
        }
        let canonical = std::fs::canonicalize(&path).unwrap_or_else(|_| path.clone());
        let o = &options;
        let key = (canonical, format!("{:?}", (o.threshold, o.label, o.spacing, o.origin, o.mode)));
        if let Some(voxels) = self.volumes.get(&key) {
            return Ok(self.scene.voxels(Arc::clone(voxels)));
        }
        let voxels = crate::read_voxels(&path, &options).map_err(|e| self.unreadable(e, &path))?;
        let voxels = Arc::new(voxels);
        self.volumes.insert(key, Arc::clone(&voxels));
        Ok(self.scene.voxels(voxels))
    }

    /// The options of a `voxels` leaf.
    fn voxel_options(&self, parameters: &Parameters) -> Result<VoxelOptions, Failure> {
        let threshold = self.optional_number(parameters, "threshold")?;
        let label = self.optional_number(parameters, "label")?;
        if threshold.is_some() && label.is_some() {
            return Err(self.fail("threshold and label exclude each other: give one"));
        }
        let mode = match parameters.get("mode") {
            None => VoxelMode::Cubes,
            Some(Json::String(m)) if m == "cubes" => VoxelMode::Cubes,
            Some(Json::String(m)) if m == "levelset" => VoxelMode::Levelset,
            Some(other) => {
                return Err(self.fail(format!(
                    "mode must be \"cubes\" or \"levelset\", not {}",
                    describe(other)
                )))
            }
        };
        Ok(VoxelOptions {
            threshold,
            label,
            spacing: self.optional_vec3(parameters, "spacing")?,
            origin: self.optional_vec3(parameters, "origin")?,
            mode,
        })
    }

    /// What `given` answers for `reference`, asked once.
    fn offer(&mut self, reference: &str) -> Option<SceneLeaf> {
        match self.offered.get(reference) {
            Some(answer) => answer.clone(),
            None => {
                let answer = (self.given)(reference);
                self.offered.insert(reference.to_owned(), answer.clone());
                answer
            }
        }
    }

    /// The error of a leaf whose reference names a solid of another kind.
    fn misnamed(&self, reference: &str, leaf: &SceneLeaf) -> Failure {
        let (what, kind) = match leaf {
            SceneLeaf::Mesh(_) => ("a mesh", "mesh"),
            SceneLeaf::Grid(_) => ("a dexel grid", "grid"),
            SceneLeaf::Voxels(_) => ("a voxel solid", "voxels"),
        };
        self.fail(format!("'{reference}' is {what}: name it with '{kind}'"))
    }

    /// A `mesh` or `grid` leaf: what `given` offers for its reference, else the file (a mesh
    /// file welded and made ready for its inside rule by `inside`).
    fn leaf(
        &mut self,
        kind: Leaf,
        name: &str,
        value: &Json,
        inside: (InsideRule, Option<f64>),
    ) -> Result<NodeId, Failure> {
        let reference = match value {
            Json::String(s) if !s.is_empty() => s,
            other => {
                return Err(self.fail(format!("{name} needs a file path, not {}", describe(other))))
            }
        };
        let leaf = match self.offer(reference) {
            // A mesh held in memory, made ready again for the rule and welding asked for.
            Some(SceneLeaf::Mesh(mesh)) if inside != (InsideRule::Auto, None) => {
                let (mesh, _) = (*mesh)
                    .clone()
                    .with_inside_rule(inside.0, inside.1)
                    .map_err(|e| self.fail(format!("{reference}: {e}")))?;
                SceneLeaf::Mesh(Arc::new(mesh))
            }
            Some(leaf) => leaf,
            None if is_voxel_file(reference) => {
                return Err(
                    self.fail(format!("'{reference}' is a voxel file: name it with 'voxels'"))
                )
            }
            None => self.read_leaf(kind, reference, inside)?,
        };
        match (kind, leaf) {
            (Leaf::Mesh, SceneLeaf::Mesh(mesh)) => Ok(self.scene.mesh(mesh)),
            (Leaf::Grid, SceneLeaf::Grid(grid)) => Ok(self.scene.grid(grid)),
            (_, leaf) => Err(self.misnamed(reference, &leaf)),
        }
    }

    /// The file `reference` (relative to the base folder) read as a mesh or a grid, once for
    /// each inside rule and welding.
    fn read_leaf(
        &mut self,
        kind: Leaf,
        reference: &str,
        (rule, weld): (InsideRule, Option<f64>),
    ) -> Result<SceneLeaf, Failure> {
        let path = self.base.join(reference);
        if let Err(source) = std::fs::metadata(&path) {
            let e = IoError::Read { path: path.clone(), source };
            return Err(self.unreadable(e, &path));
        }
        let key = (
            kind,
            std::fs::canonicalize(&path).unwrap_or_else(|_| path.clone()),
            rule,
            weld.map(f64::to_bits),
        );
        if let Some(leaf) = self.files.get(&key) {
            return Ok(leaf.clone());
        }
        let leaf = if kind == Leaf::Mesh {
            let loaded = crate::load_mesh(&path).map_err(|e| self.unreadable(e, &path))?;
            let (mesh, _) = Mesh::new(loaded.buffer)
                .and_then(|m| m.with_inside_rule(rule, weld))
                .map_err(|e| self.fail(format!("{}: {e}", path.display())))?;
            SceneLeaf::Mesh(Arc::new(mesh))
        } else {
            let file = crate::load_dex(&path).map_err(|e| self.unreadable(e, &path))?;
            SceneLeaf::Grid(Arc::new(file.grid))
        };
        self.files.insert(key, leaf.clone());
        Ok(leaf)
    }

    fn required_number(&self, parameters: &Parameters, key: &str) -> Result<f64, Failure> {
        match parameters.get(key) {
            None => Err(self.fail(format!("{key} is required"))),
            Some(value) => value.as_number().ok_or_else(|| {
                self.fail(format!("{key} must be a number, not {}", describe(value)))
            }),
        }
    }

    /// The `box` of a complement: two corners.
    fn complement_box(&self, parameters: &Parameters) -> Result<Aabb, Failure> {
        let value = parameters.get("box").ok_or_else(|| self.fail("box is required"))?;
        self.corners("box", value)
    }

    /// The affine map of a transform: scale, then rotate, then translate; or its matrix.
    fn transform(&self, parameters: &Parameters) -> Result<Affine, Failure> {
        let [scale, rotate, translate, matrix] =
            ["scale", "rotate", "translate", "matrix"].map(|k| parameters.get(k));
        if let Some(matrix) = matrix {
            if scale.is_some() || rotate.is_some() || translate.is_some() {
                return Err(
                    self.fail("matrix stands alone: no scale, rotate or translate beside it")
                );
            }
            let rows = match matrix {
                Json::Array(rows) if rows.len() == 4 => {
                    rows.iter().map(|r| r.as_numbers(4)).collect::<Option<Vec<_>>>()
                }
                _ => None,
            };
            let rows = rows.ok_or_else(|| {
                self.fail(format!("matrix needs 4 rows of 4 numbers, not {}", describe(matrix)))
            })?;
            let rows = [0, 1, 2, 3].map(|i| [0, 1, 2, 3].map(|j| rows[i][j]));
            return Affine::from_rows(rows).map_err(|e| self.core(e));
        }
        if scale.is_none() && rotate.is_none() && translate.is_none() {
            return Err(self.fail("transform needs scale, rotate, translate or matrix"));
        }
        let mut affine = Affine::identity();
        if let Some(value) = scale {
            let factors = match value {
                Json::Number(s) => Some([*s; 3]),
                other => other.as_vec3(),
            };
            let factors = factors.ok_or_else(|| {
                self.fail(format!("scale needs a number or 3 numbers, not {}", describe(value)))
            })?;
            affine = affine.then(&Affine::scale(factors));
        }
        if let Some(value) = rotate {
            affine = affine.then(&self.rotation(value)?);
        }
        if let Some(value) = translate {
            let offset = value.as_vec3().ok_or_else(|| {
                self.fail(format!("translate needs 3 numbers, not {}", describe(value)))
            })?;
            affine = affine.then(&Affine::translate(offset));
        }
        Ok(affine)
    }

    /// `rotate`: degrees about x, then y, then z, or an axis and an angle.
    fn rotation(&self, value: &Json) -> Result<Affine, Failure> {
        let wrong = || {
            self.fail(format!(
                "rotate needs 3 numbers (degrees about x, then y, then z) or \
                 {{\"axis\": [x, y, z], \"angle\": degrees}}, not {}",
                describe(value)
            ))
        };
        match value {
            Json::Array(_) => value.as_vec3().map(Affine::rotate_degrees).ok_or_else(wrong),
            Json::Object(entries) => {
                let mut axis = None;
                let mut angle = None;
                for (key, v) in entries {
                    let slot = match key.as_str() {
                        "axis" => &mut axis,
                        "angle" => &mut angle,
                        _ => {
                            return Err(self.fail(format!(
                                "unknown key '{key}' in rotate (it takes axis and angle)"
                            )))
                        }
                    };
                    if slot.replace(v).is_some() {
                        return Err(self.fail(format!("the key '{key}' appears twice in rotate")));
                    }
                }
                let axis = axis.and_then(Json::as_vec3).ok_or_else(wrong)?;
                let angle = angle.and_then(Json::as_number).ok_or_else(wrong)?;
                Affine::rotate_axis_degrees(axis, angle).map_err(|e| self.core(e))
            }
            _ => Err(wrong()),
        }
    }

    /// `shape`, `fit` and `tolerance`: the ball by default, `fit` defaulting to `default_fit`.
    fn shape(&self, parameters: &Parameters, default_fit: Fit) -> Result<Shape, Failure> {
        let fit = match parameters.get("fit") {
            None => None,
            Some(Json::String(name)) => Some(name.parse::<Fit>().map_err(|e| self.core(e))?),
            Some(other) => {
                return Err(self.fail(format!(
                    "fit must be \"best\", \"inside\" or \"outside\", not {}",
                    describe(other)
                )))
            }
        };
        let tolerance = match parameters.get("tolerance") {
            None => None,
            Some(value) => Some(value.as_number().ok_or_else(|| {
                self.fail(format!("tolerance must be a number, not {}", describe(value)))
            })?),
        };
        let tool_options = |shape: &str| {
            if fit.is_some() {
                return Err(self.fail(format!("fit does not apply to a tool ({shape})")));
            }
            if tolerance.is_some() {
                return Err(self.fail(format!("tolerance applies to the ball only, not {shape}")));
            }
            Ok(())
        };
        match parameters.get("shape") {
            None | Some(Json::String(_)) => {
                let name = match parameters.get("shape") {
                    Some(Json::String(name)) => name.as_str(),
                    _ => "ball",
                };
                if name.starts_with("g:") {
                    tool_options("generators")?;
                } else if name != "ball" && tolerance.is_some() {
                    return Err(
                        self.fail(format!("tolerance applies to the ball only, not {name}"))
                    );
                }
                Shape::parse(name, fit.unwrap_or(default_fit), tolerance).map_err(|e| self.core(e))
            }
            Some(Json::Object(entries)) => {
                let generators = match entries.as_slice() {
                    [(key, Json::Array(items))] if key == "generators" => {
                        items.iter().map(Json::as_vec3).collect::<Option<Vec<_>>>()
                    }
                    _ => None,
                };
                let generators = generators.ok_or_else(|| {
                    self.fail(
                        "shape as an object is {\"generators\": [[x, y, z], ...]} (the tool at \
                         radius 1)",
                    )
                })?;
                tool_options("generators")?;
                Shape::tool(generators).map_err(|e| self.core(e))
            }
            Some(other) => Err(self.fail(format!(
                "shape must be a name, \"g:X,Y,Z;...\" or {{\"generators\": [...]}}, not {}",
                describe(other)
            ))),
        }
    }
}

/// Whether `reference` names a voxel file by its extension (`.npy`, `.nii`, `.nii.gz`,
/// `.nrrd`, in any case).
fn is_voxel_file(reference: &str) -> bool {
    let name = reference.to_ascii_lowercase();
    [".npy", ".nii", ".nii.gz", ".nrrd"].iter().any(|e| name.ends_with(e))
}

/// A value as a message shows it: its JSON text when short, else its type.
fn describe(value: &Json) -> String {
    match value {
        Json::Null => "null".into(),
        Json::Bool(b) => b.to_string(),
        Json::Number(x) => format!("{x}"),
        Json::String(s) if s.chars().count() <= 40 => format!("{s:?}"),
        other => {
            let short = match other {
                Json::Array(items) if items.len() <= 4 => {
                    let parts: Option<Vec<String>> = items
                        .iter()
                        .map(|v| match v {
                            Json::Number(x) => Some(format!("{x}")),
                            _ => None,
                        })
                        .collect();
                    parts.map(|p| format!("[{}]", p.join(", ")))
                }
                _ => None,
            };
            short.unwrap_or_else(|| other.type_name().into())
        }
    }
}

#[cfg(test)]
#[path = "../tests/common/write_npy.rs"]
mod test_npy;

#[cfg(test)]
mod tests {
    use std::cell::Cell;

    use dexmorph::mesh::primitives::cuboid;
    use dexmorph::{dexelize, DexelizeOptions, Frame, Progress};

    use super::test_npy::write_npy;
    use super::*;

    fn block(min: [f64; 3], max: [f64; 3]) -> Arc<Mesh> {
        Arc::new(Mesh::new(cuboid(min, max)).unwrap())
    }

    fn grid_of(mesh: &Mesh) -> Arc<DexelGrid> {
        let frame = Frame::covering(&mesh.bbox(), [0.0, 0.0, 1.0], 0.25, 0.25).unwrap();
        let d = dexelize(mesh, &frame, &DexelizeOptions::default(), &Progress::default());
        Arc::new(d.unwrap().grid)
    }

    /// Every mesh reference is the box `[0, 2] x [0, 1] x [0, 1]`, every grid reference its
    /// z-up grid.
    /// Voxel files are not offered: they are read.
    fn offer(reference: &str) -> Option<SceneLeaf> {
        if is_voxel_file(reference) {
            return None;
        }
        let mesh = block([0.0; 3], [2.0, 1.0, 1.0]);
        Some(if reference.ends_with(".dex") {
            SceneLeaf::Grid(grid_of(&mesh))
        } else {
            SceneLeaf::Mesh(mesh)
        })
    }

    fn parse(text: &str) -> Result<ParsedScene, IoError> {
        parse_scene(text, Path::new(""), &offer)
    }

    fn error(text: &str) -> String {
        let e = parse(text).expect_err(text);
        assert!(matches!(e, IoError::Scene { .. }), "{e:?}");
        let message = e.to_string();
        assert!(!message.contains('\n'), "{message}");
        message
    }

    fn close(a: Aabb, b: Aabb) -> bool {
        (0..3).all(|k| (a.min[k] - b.min[k]).abs() < 1e-12 && (a.max[k] - b.max[k]).abs() < 1e-12)
    }

    #[test]
    fn every_error_names_its_node() {
        let cases = [
            (r#"{"union": [{"mesh": "a.stl"}"#, "invalid JSON: EOF while parsing a list"),
            (r#"{"mesh": "a.stl"} x"#, "invalid JSON: trailing characters"),
            (r#"[{"mesh": "a.stl"}]"#, "/: a node is a JSON object whose first key names its kind, not an array"),
            (r#"{}"#, "/: an empty object is no node: its first key names its kind (mesh, grid,"),
            (r#"{"union": [{"cube": 1}]}"#, "/union/0: unknown kind 'cube' (expected mesh, grid, union"),
            (
                r#"{"dilate": {"radius": 1, "erode": {"mesh": "a.stl"}}, "radius": 1}"#,
                "/dilate: the first key 'radius' is no kind: a node's first key names its kind ('erode' here comes later)",
            ),
            (r#"{"union": [{"mesh": "a.stl"}], "radius": 1}"#, "/union: unknown key 'radius' (union takes no parameter)"),
            (
                r#"{"transform": {"mesh": "a.stl"}, "translate": [1, 2, 3], "rotation": [0, 0, 1]}"#,
                "/transform: unknown key 'rotation' (transform takes scale, rotate, translate, matrix)",
            ),
            (r#"{"dilate": {"mesh": "a.stl"}, "radius": 1, "radius": 2}"#, "/dilate: the key 'radius' appears twice"),
            (r#"{"mesh": "a.stl", "mesh": "b.stl"}"#, "/mesh: the key 'mesh' appears twice"),
            (
                r#"{"difference": [{"mesh": "a.stl"}, {"transform": {"mesh": "a.stl"}, "rotate": [0, 30]}]}"#,
                "/difference/1/transform: rotate needs 3 numbers (degrees about x, then y, then z) or {\"axis\": [x, y, z], \"angle\": degrees}, not [0, 30]",
            ),
            (
                r#"{"transform": {"mesh": "a.stl"}, "rotate": {"axis": [0, 0, 1], "angel": 3}}"#,
                "/transform: unknown key 'angel' in rotate (it takes axis and angle)",
            ),
            (r#"{"transform": {"mesh": "a.stl"}, "rotate": {"axis": [0, 0, 1]}}"#, "/transform: rotate needs 3 numbers"),
            (r#"{"transform": {"mesh": "a.stl"}, "scale": "2"}"#, "/transform: scale needs a number or 3 numbers, not \"2\""),
            (r#"{"transform": {"mesh": "a.stl"}, "translate": 1}"#, "/transform: translate needs 3 numbers, not 1"),
            (r#"{"transform": {"mesh": "a.stl"}}"#, "/transform: transform needs scale, rotate, translate or matrix"),
            (
                r#"{"transform": {"mesh": "a.stl"}, "matrix": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], "scale": 2}"#,
                "/transform: matrix stands alone: no scale, rotate or translate beside it",
            ),
            (
                r#"{"transform": {"mesh": "a.stl"}, "matrix": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}"#,
                "/transform: matrix needs 4 rows of 4 numbers, not an array",
            ),
            (r#"{"dilate": {"mesh": "a.stl"}}"#, "/dilate: radius is required"),
            (r#"{"erode": {"mesh": "a.stl"}, "radius": "1"}"#, "/erode: radius must be a number, not \"1\""),
            (r#"{"shell": {"mesh": "a.stl"}, "radius": 1}"#, "/shell: unknown key 'radius' (shell takes thickness, shape, fit, tolerance)"),
            (r#"{"sheet": {"mesh": "a.stl"}}"#, "/sheet: thickness is required"),
            (r#"{"complement": {"mesh": "a.stl"}}"#, "/complement: box is required"),
            (r#"{"complement": {"mesh": "a.stl"}, "box": [0, 0, 0, 1, 1, 1]}"#, "/complement: box needs 2 corners of 3 numbers, not an array"),
            (r#"{"union": []}"#, "/union: union needs a non-empty array of nodes, not []"),
            (r#"{"intersection": {"mesh": "a.stl"}}"#, "/intersection: intersection needs a non-empty array of nodes, not an object"),
            (r#"{"union": [{"mesh": "a.stl"}, 3]}"#, "/union/1: a node is a JSON object whose first key names its kind, not a number"),
            (r#"{"union": [{"mesh": 3}]}"#, "/union/0/mesh: mesh needs a file path, not 3"),
            (r#"{"grid": ""}"#, "/grid: grid needs a file path, not \"\""),
            (r#"{"grid": "a.stl"}"#, "/grid: 'a.stl' is a mesh: name it with 'mesh'"),
            (r#"{"mesh": "a.dex"}"#, "/mesh: 'a.dex' is a dexel grid: name it with 'grid'"),
            (r#"{"dilate": {"mesh": "a.stl"}, "radius": 1, "shape": "sphere"}"#, "/dilate: unknown shape 'sphere'"),
            (r#"{"dilate": {"mesh": "a.stl"}, "radius": 1, "shape": 3}"#, "/dilate: shape must be a name, \"g:X,Y,Z;...\" or {\"generators\": [...]}, not 3"),
            (r#"{"dilate": {"mesh": "a.stl"}, "radius": 1, "fit": "loose"}"#, "/dilate: unknown fit 'loose' (expected inside, outside or best)"),
            (r#"{"dilate": {"mesh": "a.stl"}, "radius": 1, "fit": 1}"#, "/dilate: fit must be \"best\", \"inside\" or \"outside\", not 1"),
            (r#"{"dilate": {"mesh": "a.stl"}, "radius": 1, "shape": "cube", "tolerance": 0.1}"#, "/dilate: tolerance applies to the ball only, not cube"),
            (r#"{"dilate": {"mesh": "a.stl"}, "radius": 1, "tolerance": "0.1"}"#, "/dilate: tolerance must be a number, not \"0.1\""),
            (r#"{"dilate": {"mesh": "a.stl"}, "radius": 1, "tolerance": -1}"#, "/dilate: ball tolerance -1 must be positive and finite"),
            (r#"{"dilate": {"mesh": "a.stl"}, "radius": 1, "shape": "g:1,0,0", "fit": "best"}"#, "/dilate: fit does not apply to a tool (generators)"),
            (r#"{"dilate": {"mesh": "a.stl"}, "radius": 1, "shape": {"generators": [[1, 0, 0]]}, "tolerance": 1}"#, "/dilate: tolerance applies to the ball only, not generators"),
            (r#"{"dilate": {"mesh": "a.stl"}, "radius": 1, "shape": {"generators": [[1, 0]]}}"#, "/dilate: shape as an object is {\"generators\": [[x, y, z], ...]}"),
            (r#"{"dilate": {"mesh": "a.stl"}, "radius": 1, "shape": {"generator": [[1, 0, 0]]}}"#, "/dilate: shape as an object is {\"generators\""),
            (
                r#"{"union": [{"mesh": "a.stl"}, {"dilate": {"difference": [{"mesh": "a.stl"}, {"cube": 1}]}, "radius": 1}]}"#,
                "/union/1/dilate/difference/1: unknown kind 'cube'",
            ),
            (r#"{"union": [{"implicit": "x^2 + y^2 - 1"}]}"#, "/union/0/implicit: box is required: an implicit needs a box [[x0, y0, z0], [x1, y1, z1]]"),
            (r#"{"implicit": 1, "box": [[0, 0, 0], [1, 1, 1]]}"#, "/implicit: implicit needs an expression in x, y and z as a string, not 1"),
            (r#"{"implicit": "x", "box": [[0, 0, 0], [1, 1]]}"#, "/implicit: box needs 2 corners of 3 numbers, not an array"),
            (r#"{"implicit": "x", "box": [[0, 0, 0], [1, 1, 1]], "level": 1}"#, "/implicit: unknown key 'level' (implicit takes box)"),
            (r#"{"gyroid": 5}"#, "/gyroid: box is required: a gyroid needs a box"),
            (r#"{"schwarz-p": "5", "box": [[0, 0, 0], [1, 1, 1]]}"#, "/schwarz-p: schwarz-p needs its period as a number, not \"5\""),
            (r#"{"lidinoid": 5, "box": [[0, 0, 0], [1, 1, 1]], "rotate": [0, 30]}"#, "/lidinoid: rotate needs 3 numbers, not [0, 30]"),
            (r#"{"schwarz-d": 5, "box": [[0, 0, 0], [1, 1, 1]], "level": "0.2"}"#, "/schwarz-d: level must be a number, not \"0.2\""),
            (r#"{"sphere": 1, "radius": 2}"#, "/sphere: unknown key 'radius' (sphere takes center)"),
            (r#"{"sphere": [0, 0, 0]}"#, "/sphere: sphere needs its radius as a number, not [0, 0, 0]"),
            (r#"{"sphere": 1, "center": [0, 0]}"#, "/sphere: center needs 3 numbers, not [0, 0]"),
            (r#"{"box": 1}"#, "/box: box needs 2 corners of 3 numbers, not 1"),
            (r#"{"rounded-box": [[0, 0, 0], [1, 1, 1]]}"#, "/rounded-box: radius is required"),
            (r#"{"cylinder": 1, "base": [0, 0, 0]}"#, "/cylinder: top is required"),
            (r#"{"cone": 1, "base": [0, 0, 0], "top": [0, 0, 1]}"#, "/cone: unknown key 'top' (cone takes base, apex)"),
            (r#"{"torus": 3}"#, "/torus: minor is required"),
            (r#"{"torus": 3, "minor": 1, "axis": 1}"#, "/torus: axis needs 3 numbers, not 1"),
            (r#"{"voxels": "a.npy", "threshold": 1, "label": 2}"#, "/voxels: threshold and label exclude each other: give one"),
            (r#"{"voxels": "a.npy", "mode": "smooth"}"#, "/voxels: mode must be \"cubes\" or \"levelset\", not \"smooth\""),
            (r#"{"voxels": "a.npy", "spacing": 1}"#, "/voxels: spacing needs 3 numbers, not 1"),
            (r#"{"voxels": "a.NPY", "spacing": [1, 1, 1]}"#, "/voxels: a .npy file holds no geometry: spacing (the voxel's sides) and origin"),
            (r#"{"voxels": 3}"#, "/voxels: voxels needs a file path, not 3"),
            (r#"{"voxels": "a.stl"}"#, "/voxels: 'a.stl' is a mesh: name it with 'mesh'"),
            (r#"{"union": [{"mesh": "scan.nii.gz"}]}"#, "/union/0/mesh: 'scan.nii.gz' is a voxel file: name it with 'voxels'"),
            (r#"{"voxels": "none.nrrd"}"#, "/voxels: cannot read none.nrrd: "),
        ];
        for (text, expected) in cases {
            let message = error(text);
            assert!(message.starts_with(expected), "{text}\n  gave {message}\n  not  {expected}");
        }
    }

    #[test]
    fn the_core_refuses_with_the_node_path() {
        let cases = [
            r#"{"dilate": {"mesh": "a.stl"}, "radius": -1}"#,
            r#"{"shell": {"mesh": "a.stl"}, "thickness": 0}"#,
            r#"{"transform": {"mesh": "a.stl"}, "scale": 0}"#,
            r#"{"transform": {"mesh": "a.stl"}, "matrix": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]]}"#,
            r#"{"transform": {"mesh": "a.stl"}, "rotate": {"axis": [0, 0, 0], "angle": 30}}"#,
            r#"{"union": [{"transform": {"grid": "a.dex"}, "scale": [1, 2, 1]}]}"#,
        ];
        for text in cases {
            let message = error(text);
            let node = message.split(':').next().unwrap_or_default();
            assert!(
                ["/dilate", "/shell", "/transform", "/union/0/transform"].contains(&node),
                "{text}: {message}"
            );
            assert!(!message.contains("invalid parameter"), "{message}");
        }
    }

    #[test]
    fn leaf_files_are_read_relative_to_the_scene_once_and_named_when_unreadable() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("parts")).unwrap();
        let mesh = cuboid([0.0; 3], [1.0, 1.0, 1.0]);
        let mut obj = String::new();
        for v in &mesh.vertices {
            obj.push_str(&format!("v {} {} {}\n", v[0], v[1], v[2]));
        }
        for t in &mesh.triangles {
            obj.push_str(&format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1));
        }
        std::fs::write(dir.path().join("parts/cube.obj"), obj).unwrap();
        let scene = r#"{"union": [{"mesh": "parts/cube.obj"},
            {"transform": {"mesh": "parts/../parts/cube.obj"}, "translate": [1, 0, 0]},
            {"transform": {"mesh": "./parts/cube.obj"}, "translate": [0, 1, 0]}]}"#;
        let path = dir.path().join("scene.json");
        std::fs::write(&path, scene).unwrap();
        let parsed = read_scene(&path).unwrap();
        let bbox = parsed.scene.bbox(parsed.root);
        assert!(close(bbox, Aabb { min: [0.0; 3], max: [2.0, 2.0, 1.0] }), "{bbox:?}");
        // One mesh leaf, two transforms, the union.
        assert_eq!(parsed.scene.len(), 4);

        let missing = r#"{"union": [{"mesh": "parts/cube.obj"}, {"dilate": {"mesh": "parts/none.stl"}, "radius": 1}]}"#;
        std::fs::write(&path, missing).unwrap();
        let message = read_scene(&path).unwrap_err().to_string();
        let expected = format!(
            "{}: /union/1/dilate/mesh: cannot read {}: ",
            path.display(),
            dir.path().join("parts/none.stl").display()
        );
        assert!(message.starts_with(&expected), "{message}");

        std::fs::write(dir.path().join("parts/bad.stl"), b"solid x\nfacet\n").unwrap();
        std::fs::write(&path, r#"{"mesh": "parts/bad.stl"}"#).unwrap();
        let message = read_scene(&path).unwrap_err().to_string();
        let bad = dir.path().join("parts/bad.stl");
        assert!(message.starts_with(&format!("{}: /mesh: {}: ", path.display(), bad.display())));
        std::fs::write(&path, r#"{"grid": "parts/cube.obj"}"#).unwrap();
        let message = read_scene(&path).unwrap_err().to_string();
        assert!(message.contains("/grid: ") && message.contains("not a .dex file"), "{message}");
        std::fs::write(&path, "{\"mesh\": \n").unwrap();
        let message = read_scene(&path).unwrap_err().to_string();
        assert!(message.starts_with(&format!("{}: invalid JSON: ", path.display())), "{message}");
        let message = read_scene(&dir.path().join("none.json")).unwrap_err().to_string();
        assert!(message.starts_with("cannot read "), "{message}");
    }

    #[test]
    fn each_reference_is_offered_once_and_shared() {
        let asked = Cell::new(0);
        let mesh = block([0.0; 3], [1.0; 3]);
        let given = |reference: &str| {
            asked.set(asked.get() + 1);
            (reference == "<memory 0>").then(|| SceneLeaf::Mesh(mesh.clone()))
        };
        let text = r#"{"union": [{"mesh": "<memory 0>"}, {"transform": {"mesh": "<memory 0>"},
            "translate": [3, 0, 0]}, {"mesh": "<memory 0>"}]}"#;
        let parsed = parse_scene(text, Path::new("/nonexistent"), &given).unwrap();
        assert_eq!(asked.get(), 1);
        assert_eq!(parsed.scene.len(), 3);
        let bbox = parsed.scene.bbox(parsed.root);
        assert!(close(bbox, Aabb { min: [0.0; 3], max: [4.0, 1.0, 1.0] }), "{bbox:?}");
        let e = parse_scene(r#"{"mesh": "<memory 1>"}"#, Path::new("/nonexistent"), &given);
        let message = e.unwrap_err().to_string();
        assert!(message.starts_with("/mesh: cannot read /nonexistent/<memory 1>: "), "{message}");
    }

    #[test]
    fn a_transform_scales_then_rotates_then_translates() {
        // The box [0, 2] x [0, 1] x [0, 1], scaled by 2, turned 90 degrees about z, moved.
        let text = r#"{"transform": {"mesh": "a.stl"}, "translate": [10, 0, 0],
            "rotate": [0, 0, 90], "scale": 2}"#;
        let p = parse(text).unwrap();
        let expected = Aabb { min: [8.0, 0.0, 0.0], max: [10.0, 4.0, 2.0] };
        assert!(close(p.scene.bbox(p.root), expected), "{:?}", p.scene.bbox(p.root));
        let text = r#"{"transform": {"mesh": "a.stl"}, "scale": [1, 2, 3],
            "rotate": {"axis": [1, 0, 0], "angle": 90}}"#;
        let p = parse(text).unwrap();
        let expected = Aabb { min: [0.0, -3.0, 0.0], max: [2.0, 0.0, 2.0] };
        assert!(close(p.scene.bbox(p.root), expected), "{:?}", p.scene.bbox(p.root));
        // Degrees about x, then about y: (x, y, z) -> (x, -z, y) -> (y, -z, -x).
        let text = r#"{"transform": {"mesh": "a.stl"}, "rotate": [90, 90, 0]}"#;
        let p = parse(text).unwrap();
        let expected = Aabb { min: [0.0, -1.0, -2.0], max: [1.0, 0.0, 0.0] };
        assert!(close(p.scene.bbox(p.root), expected), "{:?}", p.scene.bbox(p.root));
        let text = r#"{"transform": {"mesh": "a.stl"}, "matrix": [[0, -1, 0, 5], [1, 0, 0, 0],
            [0, 0, 1, 0], [0, 0, 0, 1]]}"#;
        let p = parse(text).unwrap();
        let expected = Aabb { min: [4.0, 0.0, 0.0], max: [5.0, 2.0, 1.0] };
        assert!(close(p.scene.bbox(p.root), expected), "{:?}", p.scene.bbox(p.root));
    }

    #[test]
    fn the_text_is_the_document_without_whitespace() {
        let text =
            "{ \"union\" :\n [ {\"mesh\": \"a b.stl\"},\t{\"mesh\": \"a\\\" \\\\ b.stl\"} ] }\n";
        let p = parse(text).unwrap();
        assert_eq!(p.text, r#"{"union":[{"mesh":"a b.stl"},{"mesh":"a\" \\ b.stl"}]}"#);
    }

    /// The JSON blocks of `docs/scene-format.md`: every one is a scene this parser reads, and
    /// reads back the same from its compact text.
    #[test]
    fn every_example_of_the_specification_reads_and_reads_back() {
        let spec = include_str!("../../../docs/scene-format.md");
        let mut blocks = Vec::new();
        let mut current: Option<String> = None;
        for line in spec.lines() {
            match (&mut current, line.trim()) {
                (None, "```json") => current = Some(String::new()),
                (Some(block), "```") => {
                    blocks.push(std::mem::take(block));
                    current = None;
                }
                (Some(block), _) => {
                    block.push_str(line);
                    block.push('\n');
                }
                (None, _) => {}
            }
        }
        assert!(blocks.len() >= 8, "{} examples", blocks.len());
        // The voxel file the examples name.
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("scans")).unwrap();
        write_npy(&dir.path().join("scans/part.npy"), [4, 4, 4], &[1; 64]);
        let parse = |text: &str| parse_scene(text, dir.path(), &offer);
        for block in &blocks {
            let first = parse(block).unwrap_or_else(|e| panic!("{block}: {e}"));
            let again = parse(&first.text).unwrap();
            assert_eq!(again.text, first.text);
            assert_eq!(again.scene.len(), first.scene.len());
            let (a, b) = (first.scene.bbox(first.root), again.scene.bbox(again.root));
            assert!(close(a, b), "{block}: {a:?} {b:?}");
        }
    }

    /// A union of `n` moved boxes, `n` transforms nested in each other, and `n` nodes of
    /// unions nested in each other (each of the one below and box `a`, box `b` at the bottom).
    fn flat_and_deep(n: usize) -> [String; 3] {
        let items: Vec<String> = (1..=n)
            .map(|k| format!(r#"{{"transform": {{"mesh": "a.stl"}}, "translate": [{k}, 0, 0]}}"#))
            .collect();
        let flat = format!(r#"{{"union": [{}]}}"#, items.join(", "));
        let mut deep = String::from(r#"{"mesh": "a.stl"}"#);
        for _ in 1..n {
            deep = format!(r#"{{"transform": {deep}, "translate": [1, 0, 0]}}"#);
        }
        let leaf = r#"{"mesh": "a.stl"}"#;
        let unions = format!(
            "{}{}{}",
            r#"{"union": ["#.repeat(n - 2),
            r#"{"mesh": "b.stl"}"#,
            format!(", {leaf}]}}").repeat(n - 2)
        );
        [flat, deep, unions]
    }

    #[test]
    fn ten_thousand_nodes_flat_or_nested_parse_and_drop_on_a_small_stack() {
        let [flat, deep, unions] = flat_and_deep(10_000);
        let run = move || {
            let p = parse(&flat).unwrap();
            assert_eq!(p.scene.len(), 1 + 10_000 + 1);
            let bbox = p.scene.bbox(p.root);
            assert!(
                close(bbox, Aabb { min: [1.0, 0.0, 0.0], max: [10_002.0, 1.0, 1.0] }),
                "{bbox:?}"
            );
            let p = parse(&deep).unwrap();
            assert_eq!(p.scene.len(), 10_000);
            let bbox = p.scene.bbox(p.root);
            assert!(close(bbox, Aabb { min: [9_999.0, 0.0, 0.0], max: [10_001.0, 1.0, 1.0] }));
            drop(p);
            let p = parse(&unions).unwrap();
            assert_eq!(p.scene.len(), 10_000);
            // A document nested 200,000 deep that fails at its end is dropped without
            // recursion too.
            let broken =
                format!("{}{{\"mesh\": \"a.stl\"}}{}", "[".repeat(200_000), "]".repeat(199_999));
            assert!(error(&broken).contains("invalid JSON"));
            let unknown = format!(
                r#"{{"union": [{}, {{"cube": 1}}]}}"#,
                "[".repeat(100_000) + &"]".repeat(100_000)
            );
            assert!(error(&unknown).starts_with("/union/0: a node is a JSON object"));
        };
        std::thread::Builder::new().stack_size(256 * 1024).spawn(run).unwrap().join().unwrap();
    }

    #[test]
    fn implicit_leaves_are_bounded_by_their_boxes_and_name_their_errors() {
        let b = Aabb { min: [-1.0, -2.0, -3.0], max: [1.0, 2.0, 3.0] };
        let cases = [
            (r#"{"implicit": "x^2 + y^2 + z^2 - 1", "box": [[-1, -2, -3], [1, 2, 3]]}"#, b),
            (r#"{"gyroid": 2, "box": [[-1, -2, -3], [1, 2, 3]], "rotate": [0, 0, 30]}"#, b),
            (r#"{"schwarz-p": 2, "box": [[-1, -2, -3], [1, 2, 3]], "level": 0.3}"#, b),
            (
                r#"{"sphere": 1, "center": [1, 2, 3]}"#,
                Aabb { min: [0.0, 1.0, 2.0], max: [2.0, 3.0, 4.0] },
            ),
            (r#"{"sphere": 2}"#, Aabb { min: [-2.0; 3], max: [2.0; 3] }),
            (r#"{"box": [[-1, -2, -3], [1, 2, 3]]}"#, b),
            (r#"{"rounded-box": [[-1, -2, -3], [1, 2, 3]], "radius": 0.5}"#, b),
            (
                r#"{"cylinder": 1, "base": [0, 0, 0], "top": [0, 0, 5]}"#,
                Aabb { min: [-1.0, -1.0, 0.0], max: [1.0, 1.0, 5.0] },
            ),
            (
                r#"{"torus": 3, "minor": 1, "center": [0, 0, 1]}"#,
                Aabb { min: [-4.0, -4.0, 0.0], max: [4.0, 4.0, 2.0] },
            ),
            (
                r#"{"transform": {"box": [[0, 0, 0], [2, 1, 1]]}, "translate": [1, 0, 0]}"#,
                Aabb { min: [1.0, 0.0, 0.0], max: [3.0, 1.0, 1.0] },
            ),
        ];
        for (text, expected) in cases {
            let p = parse(text).unwrap_or_else(|e| panic!("{text}: {e}"));
            let bbox = p.scene.bbox(p.root);
            let near = (0..3).all(|k| {
                (bbox.min[k] - expected.min[k]).abs() < 1e-9
                    && (bbox.max[k] - expected.max[k]).abs() < 1e-9
            });
            assert!(near, "{text}: {bbox:?}");
        }
        // The core's parse error, its column kept, behind the node's path.
        let message =
            error(r#"{"union": [{"implicit": "x^2 + * y", "box": [[0, 0, 0], [1, 1, 1]]}]}"#);
        assert!(message.starts_with("/union/0/implicit: "), "{message}");
        assert!(message.contains("column"), "{message}");
        assert!(!message.contains("invalid parameter"), "{message}");
        let message = error(r#"{"sphere": -1}"#);
        assert!(message.starts_with("/sphere: "), "{message}");
        let message = error(r#"{"gyroid": 0, "box": [[0, 0, 0], [1, 1, 1]]}"#);
        assert!(message.starts_with("/gyroid: "), "{message}");
    }

    #[test]
    fn voxel_leaves_are_read_with_their_options_once_per_file_and_options() {
        let dir = tempfile::tempdir().unwrap();
        // [i, j, k] = x, y, z: a 2 x 3 x 4 array, every voxel 1 but (0, 0, 0), which is 0.
        let mut data = vec![1u8; 24];
        data[0] = 0;
        write_npy(&dir.path().join("part.npy"), [2, 3, 4], &data);
        let text = r#"{"union": [
            {"voxels": "part.npy", "spacing": [0.5, 1, 2], "origin": [10, 20, 30]},
            {"voxels": "./part.npy", "spacing": [0.5, 1, 2], "origin": [10, 20, 30]},
            {"voxels": "part.npy", "spacing": [0.5, 1, 2], "origin": [10, 20, 30], "label": 1}]}"#;
        let p = parse_scene(text, dir.path(), &|_| None).unwrap();
        // Voxel centres from the origin at the spacing, each voxel half a spacing around.
        let bbox = p.scene.bbox(p.root);
        let expected = Aabb { min: [9.75, 19.5, 29.0], max: [10.75, 22.5, 37.0] };
        assert!(close(bbox, expected), "{bbox:?}");
        // The file read once for the first two leaves, again for the other options.
        assert_eq!(p.scene.leaves(), 2, "{} leaves", p.scene.leaves());
        let missing = parse_scene(r#"{"voxels": "part.npy"}"#, dir.path(), &|_| None);
        let message = missing.unwrap_err().to_string();
        assert!(message.starts_with("/voxels: ") && message.contains("spacing"), "{message}");
        assert!(!message.contains('\n'), "{message}");

        let made = Voxels::cubes_from_mask([1, 1, 1], &[true], Affine::identity()).unwrap();
        let made = Arc::new(made);
        let given = |r: &str| (r == "<memory 0>").then(|| SceneLeaf::Voxels(Arc::clone(&made)));
        let p = parse_scene(r#"{"voxels": "<memory 0>"}"#, dir.path(), &given).unwrap();
        assert!(close(p.scene.bbox(p.root), Aabb { min: [-0.5; 3], max: [0.5; 3] }));
        let e = parse_scene(r#"{"voxels": "<memory 0>", "label": 1}"#, dir.path(), &given);
        let message = e.unwrap_err().to_string();
        assert!(message.starts_with("/voxels: '<memory 0>' is a voxel solid made already"));
        let e = parse_scene(r#"{"mesh": "<memory 0>"}"#, dir.path(), &given);
        let message = e.unwrap_err().to_string();
        assert_eq!(message, "/mesh: '<memory 0>' is a voxel solid: name it with 'voxels'");
    }

    #[test]
    fn scene_files_are_told_by_extension() {
        assert!(is_scene(Path::new("a/b.json")));
        assert!(is_scene(Path::new("B.JSON")));
        assert!(!is_scene(Path::new("b.stl")));
        assert!(!is_scene(Path::new("json")));
    }
}
