//! 3MF: a zip package of XML model parts (3MF core specification, with the `p:path`
//! references of the production extension).
//!
//! The root model part is the target of the package relationship of type
//! [`MODEL_RELATIONSHIP`] in `_rels/.rels`, else `3D/3dmodel.model`. The output is the union
//! of every `<build><item>`: each object instantiated through its `<components>` (which may
//! point into other model parts with `p:path`), placed by the composition of the component
//! and item transforms, and converted from the root model's `unit` to millimetres. A placement
//! that mirrors (negative determinant) flips the triangles so that they keep facing outwards.
//! Object types are not distinguished.

use std::collections::{HashMap, HashSet};
use std::io::{Cursor, Read};

use dexmorph::MeshBuffer;
use quick_xml::events::{BytesStart, Event};
use quick_xml::name::ResolveResult;
use quick_xml::NsReader;

use crate::{Format, IoError, LoadedMesh};

/// The package relationship type of the root 3D model part.
const MODEL_RELATIONSHIP: &str = "http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel";
const CORE_NS: &str = "http://schemas.microsoft.com/3dmanufacturing/core/2015/02";
const PRODUCTION_NS: &str = "http://schemas.microsoft.com/3dmanufacturing/production/2015/06";
const DEFAULT_ROOT: &str = "3D/3dmodel.model";

/// How far a build may expand its file through instancing: vertices, triangles and object
/// instances are each limited to `max(EXPANSION_FLOOR, EXPANSION_PER_BYTE * file size)`.
const EXPANSION_FLOOR: u64 = 1 << 22;
const EXPANSION_PER_BYTE: u64 = 1024;

/// Deflate expands at most about 1032 times: decompressed parts beyond this multiple of the
/// file size (plus a little) can only come from entries sharing their data (a zip bomb).
const INFLATE_PER_BYTE: u64 = 1100;
const INFLATE_SLACK: u64 = 1 << 20;

pub(crate) fn read(bytes: &[u8]) -> Result<LoadedMesh, IoError> {
    let mut package = Package::open(bytes)?;
    let root_name = package.root_model_name()?;
    let models = load_models(&mut package, root_name)?;
    let root = &models.models[0];
    let scale = unit_scale(root.unit.as_deref())?;
    let limit = EXPANSION_FLOOR.max(EXPANSION_PER_BYTE.saturating_mul(bytes.len() as u64));
    let counts = models.count_build(limit, bytes.len())?;
    let mut buffer = MeshBuffer {
        vertices: Vec::with_capacity(counts.vertices as usize),
        triangles: Vec::with_capacity(counts.triangles as usize),
    };
    for item in &root.build {
        models.emit(item.target, &item.transform, scale, &mut buffer)?;
    }
    Ok(LoadedMesh {
        buffer,
        format: Format::ThreeMf,
        unit: root.unit.clone(),
        objects: root.build.len(),
    })
}

fn error(message: impl Into<String>) -> IoError {
    IoError::ThreeMf(message.into())
}

/// Millimetres per unit of the model's `unit` attribute (millimetres when absent).
fn unit_scale(unit: Option<&str>) -> Result<f64, IoError> {
    Ok(match unit.unwrap_or("millimeter") {
        "micron" => 0.001,
        "millimeter" => 1.0,
        "centimeter" => 10.0,
        "inch" => 25.4,
        "foot" => 304.8,
        "meter" => 1000.0,
        other => return Err(error(format!("unknown unit '{other}'"))),
    })
}

/// The zip archive, with a budget on how much it may inflate.
struct Package<'a> {
    archive: zip::ZipArchive<Cursor<&'a [u8]>>,
    /// Entry indices by ASCII-lowercased name, the first entry of a name winning.
    folded: HashMap<Vec<u8>, usize>,
    budget: u64,
}

impl<'a> Package<'a> {
    fn open(bytes: &'a [u8]) -> Result<Self, IoError> {
        let archive = zip::ZipArchive::new(Cursor::new(bytes))
            .map_err(|e| error(format!("not a zip archive ({e})")))?;
        let mut folded = HashMap::new();
        for (index, name) in archive.file_names_raw().enumerate() {
            folded.entry(name.to_ascii_lowercase()).or_insert(index);
        }
        Ok(Package {
            archive,
            folded,
            budget: INFLATE_SLACK
                .saturating_add(INFLATE_PER_BYTE.saturating_mul(bytes.len() as u64)),
        })
    }

    /// The archive entry for a part name: exact, else ignoring ASCII case (OPC part names
    /// compare case-insensitively).
    fn entry(&self, part: &str) -> Option<usize> {
        self.archive
            .index_for_name(part)
            .or_else(|| self.folded.get(part.to_ascii_lowercase().as_bytes()).copied())
    }

    fn read(&mut self, part: &str, index: usize) -> Result<Vec<u8>, IoError> {
        let cannot = |e: &dyn std::fmt::Display| error(format!("cannot read {part}: {e}"));
        let file = self.archive.by_index(index).map_err(|e| cannot(&e))?;
        let mut data = Vec::new();
        file.take(self.budget.saturating_add(1)).read_to_end(&mut data).map_err(|e| cannot(&e))?;
        let used = data.len() as u64;
        if used > self.budget {
            return Err(error(format!(
                "{part} inflates beyond {} times the size of the package",
                INFLATE_PER_BYTE
            )));
        }
        self.budget -= used;
        Ok(data)
    }

    /// The name of the root model part, without a leading slash.
    fn root_model_name(&mut self) -> Result<String, IoError> {
        let target = match self.entry("_rels/.rels") {
            Some(index) => {
                let rels = self.read("_rels/.rels", index)?;
                model_relationship(&rels)?
            }
            None => None,
        };
        if let Some(target) = target {
            let name = part_name(&target);
            if self.entry(&name).is_some() {
                return Ok(name);
            }
            if self.entry(DEFAULT_ROOT).is_none() {
                return Err(error(format!("missing {name}")));
            }
        }
        if self.entry(DEFAULT_ROOT).is_some() {
            Ok(DEFAULT_ROOT.to_string())
        } else {
            Err(error(format!("missing {DEFAULT_ROOT}")))
        }
    }
}

/// A part name from a target or `p:path`: absolute within the package, without the slash.
fn part_name(target: &str) -> String {
    target.trim_start_matches('/').to_string()
}

/// The target of the 3D model relationship in `_rels/.rels`, if there is one.
fn model_relationship(rels: &[u8]) -> Result<Option<String>, IoError> {
    let mut reader = NsReader::from_reader(rels);
    loop {
        let event = reader.read_event().map_err(|e| xml_error("_rels/.rels", &reader, &e))?;
        match event {
            Event::Start(e) | Event::Empty(e) if e.local_name().as_ref() == "Relationship" => {
                let mut kind = None;
                let mut target = None;
                for attribute in e.attributes().with_checks(false) {
                    let attribute = attribute.map_err(|e| error(format!("_rels/.rels: {e}")))?;
                    let value = attribute_value(&attribute, "_rels/.rels")?;
                    match attribute.key.local_name().as_ref() {
                        "Type" => kind = Some(value),
                        "Target" => target = Some(value),
                        _ => {}
                    }
                }
                if kind.as_deref() == Some(MODEL_RELATIONSHIP) {
                    if let Some(target) = target {
                        return Ok(Some(target));
                    }
                }
            }
            Event::Eof => return Ok(None),
            _ => {}
        }
    }
}

fn xml_error(part: &str, reader: &NsReader<&[u8]>, e: &quick_xml::Error) -> IoError {
    error(format!("{part}: XML error at byte {}: {e}", reader.error_position()))
}

fn attribute_value(
    attribute: &quick_xml::events::attributes::Attribute,
    part: &str,
) -> Result<String, IoError> {
    attribute
        .normalized_value(quick_xml::XmlVersion::Implicit1_0)
        .map(|v| v.into_owned())
        .map_err(|e| error(format!("{part}: {e}")))
}

/// An affine map in 3MF's row-vector convention: `p' = p * linear + translation`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Transform {
    /// `linear[r][c]` is `m_rc` of the 12-number attribute.
    linear: [[f64; 3]; 3],
    translation: [f64; 3],
}

impl Transform {
    const IDENTITY: Transform = Transform {
        linear: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        translation: [0.0; 3],
    };

    /// Parses "m00 m01 m02 m10 m11 m12 m20 m21 m22 m30 m31 m32".
    fn parse(text: &str) -> Option<Transform> {
        let mut m = [0.0; 12];
        let mut words = text.split_ascii_whitespace();
        for slot in &mut m {
            *slot = parse_number(words.next()?)?;
        }
        if words.next().is_some() {
            return None;
        }
        Some(Transform {
            linear: [[m[0], m[1], m[2]], [m[3], m[4], m[5]], [m[6], m[7], m[8]]],
            translation: [m[9], m[10], m[11]],
        })
    }

    fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        let l = &self.linear;
        std::array::from_fn(|c| {
            p[0] * l[0][c] + p[1] * l[1][c] + p[2] * l[2][c] + self.translation[c]
        })
    }

    /// `self` first, then `outer`.
    fn then(&self, outer: &Transform) -> Transform {
        let a = &self.linear;
        let b = &outer.linear;
        Transform {
            linear: std::array::from_fn(|r| {
                std::array::from_fn(|c| a[r][0] * b[0][c] + a[r][1] * b[1][c] + a[r][2] * b[2][c])
            }),
            translation: outer.apply(self.translation),
        }
    }

    fn determinant(&self) -> f64 {
        let m = &self.linear;
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    }
}

/// A finite number (3MF's ST_Number has no infinities or NaN).
fn parse_number(text: &str) -> Option<f64> {
    text.parse::<f64>().ok().filter(|v| v.is_finite())
}

/// An object in a model part: `(part index, object id)`.
type Key = (usize, u32);

#[derive(Debug)]
struct Placement {
    target: Key,
    transform: Transform,
}

#[derive(Debug, Default)]
struct Object {
    vertices: Vec<[f64; 3]>,
    triangles: Vec<[u32; 3]>,
    components: Vec<Placement>,
}

#[derive(Debug, Default)]
struct Model {
    unit: Option<String>,
    objects: HashMap<u32, Object>,
    build: Vec<Placement>,
}

/// Every model part the build reaches, the root first.
struct Models {
    names: PartNames,
    models: Vec<Model>,
}

/// Model part names in the order they were first referenced, the root first.
struct PartNames {
    names: Vec<String>,
    /// Indices by ASCII-lowercased name (part names compare case-insensitively).
    index: HashMap<String, usize>,
}

impl PartNames {
    fn new(root: String) -> Self {
        let index = HashMap::from([(root.to_ascii_lowercase(), 0)]);
        PartNames { names: vec![root], index }
    }

    /// The index of a part, registered if new.
    fn index_of(&mut self, name: String) -> usize {
        let next = self.names.len();
        let index = *self.index.entry(name.to_ascii_lowercase()).or_insert(next);
        if index == next {
            self.names.push(name);
        }
        index
    }
}

fn load_models(package: &mut Package, root_name: String) -> Result<Models, IoError> {
    let mut models = Models { names: PartNames::new(root_name), models: Vec::new() };
    while models.models.len() < models.names.names.len() {
        let index = models.models.len();
        let name = models.names.names[index].clone();
        let entry = package.entry(&name).ok_or_else(|| error(format!("missing {name}")))?;
        let xml = package.read(&name, entry)?;
        let model = parse_model(&xml, &name, index, &mut models.names)?;
        models.models.push(model);
    }
    Ok(models)
}

#[derive(Debug, Clone, Copy, Default)]
struct Counts {
    vertices: u64,
    triangles: u64,
    instances: u64,
}

impl Counts {
    fn add(&mut self, other: Counts) {
        self.vertices = self.vertices.saturating_add(other.vertices);
        self.triangles = self.triangles.saturating_add(other.triangles);
        self.instances = self.instances.saturating_add(other.instances);
    }
}

impl Models {
    fn describe(&self, (part, id): Key) -> String {
        if part == 0 {
            format!("object {id}")
        } else {
            format!("object {id} in {}", self.names.names[part])
        }
    }

    fn object(&self, key: Key, referrer: impl FnOnce() -> String) -> Result<&Object, IoError> {
        self.models[key.0].objects.get(&key.1).ok_or_else(|| {
            let place =
                if key.0 == 0 { String::new() } else { format!(" in {}", self.names.names[key.0]) };
            error(format!("{} references unknown object {}{place}", referrer(), key.1))
        })
    }

    /// What the build expands to; fails on unknown objects, component cycles and builds
    /// beyond the expansion limit.
    fn count_build(&self, limit: u64, file_size: usize) -> Result<Counts, IoError> {
        let mut memo: HashMap<Key, Counts> = HashMap::new();
        let mut open: HashSet<Key> = HashSet::new();
        let mut total = Counts::default();
        for (i, item) in self.models[0].build.iter().enumerate() {
            self.object(item.target, || format!("build item {i}"))?;
            let mut stack = vec![(item.target, false)];
            while let Some((key, expanded)) = stack.pop() {
                if memo.contains_key(&key) {
                    continue;
                }
                let object = self.object(key, || "a component".into())?;
                if expanded {
                    let mut counts = Counts {
                        vertices: object.vertices.len() as u64,
                        triangles: object.triangles.len() as u64,
                        instances: 1,
                    };
                    for c in &object.components {
                        counts.add(memo.get(&c.target).copied().unwrap_or_default());
                    }
                    memo.insert(key, counts);
                    open.remove(&key);
                    continue;
                }
                // A cycle is caught below, before a component already open is pushed.
                open.insert(key);
                stack.push((key, true));
                for (c, component) in object.components.iter().enumerate() {
                    self.object(component.target, || {
                        format!("component {c} of {}", self.describe(key))
                    })?;
                    if open.contains(&component.target) {
                        return Err(error(format!(
                            "component cycle through {}",
                            self.describe(component.target)
                        )));
                    }
                    if !memo.contains_key(&component.target) {
                        stack.push((component.target, false));
                    }
                }
            }
            total.add(memo.get(&item.target).copied().unwrap_or_default());
        }
        let limit = limit.min(u64::from(u32::MAX));
        for (what, n) in [
            ("vertices", total.vertices),
            ("triangles", total.triangles),
            ("object instances", total.instances),
        ] {
            if n > limit {
                return Err(error(format!(
                    "the build expands to {n} {what}, more than the {limit} allowed for a file of {file_size} bytes"
                )));
            }
        }
        Ok(total)
    }

    /// Appends one placed object with all its components (the build was counted, so there is
    /// no cycle and everything fits).
    fn emit(
        &self,
        target: Key,
        transform: &Transform,
        scale: f64,
        out: &mut MeshBuffer,
    ) -> Result<(), IoError> {
        let mut stack = vec![(target, *transform)];
        while let Some((key, transform)) = stack.pop() {
            let object = self.object(key, || "a component".into())?;
            let base = out.vertices.len() as u32;
            out.vertices
                .extend(object.vertices.iter().map(|&p| transform.apply(p).map(|c| c * scale)));
            let mirrored = transform.determinant() < 0.0;
            out.triangles.extend(object.triangles.iter().map(|t| {
                let [a, b, c] = t.map(|i| base + i);
                if mirrored {
                    [a, c, b]
                } else {
                    [a, b, c]
                }
            }));
            for component in object.components.iter().rev() {
                stack.push((component.target, component.transform.then(&transform)));
            }
        }
        Ok(())
    }
}

/// Where the parser is in the element tree (only the elements it reads).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Tag {
    Model,
    Resources,
    Object,
    Mesh,
    Vertices,
    Triangles,
    Components,
    Build,
    Other,
}

/// Parses one model part. `names` holds the parts known so far; parts named by `p:path` are
/// added to it.
fn parse_model(
    xml: &[u8],
    part: &str,
    part_index: usize,
    names: &mut PartNames,
) -> Result<Model, IoError> {
    let mut reader = NsReader::from_reader(xml);
    let mut stack: Vec<Tag> = Vec::new();
    let mut model = Model::default();
    let mut seen_model = false;
    let mut current: Option<(u32, Object)> = None;
    loop {
        let (core, event) = match reader.read_resolved_event() {
            Ok((namespace, event)) => (
                match namespace {
                    ResolveResult::Bound(ns) => ns.0 == CORE_NS,
                    ResolveResult::Unbound => true,
                    ResolveResult::Unknown(_) => false,
                },
                event,
            ),
            Err(e) => return Err(xml_error(part, &reader, &e)),
        };
        let (element, empty) = match event {
            Event::Start(e) => (e, false),
            Event::Empty(e) => (e, true),
            Event::End(_) => {
                if stack.pop() == Some(Tag::Object) {
                    finish_object(&mut current, &mut model, part, part_index)?;
                }
                continue;
            }
            Event::Eof => break,
            _ => continue,
        };
        let parent = stack.last().copied();
        let local = element.local_name();
        let tag = match (parent, core.then_some(local.as_ref())) {
            (None, Some("model")) => {
                seen_model = true;
                model.unit = attributes(&reader, &element, part)?.remove("unit");
                Tag::Model
            }
            (None, _) => {
                return Err(error(format!("{part}: the root element is not <model>")));
            }
            (Some(Tag::Model), Some("resources")) => Tag::Resources,
            (Some(Tag::Model), Some("build")) => Tag::Build,
            (Some(Tag::Resources), Some("object")) => {
                let mut a = attributes(&reader, &element, part)?;
                let id = object_id(a.remove("id"), || format!("{part}: an object"))?;
                if model.objects.contains_key(&id) {
                    return Err(error(format!("{part}: duplicate object id {id}")));
                }
                current = Some((id, Object::default()));
                Tag::Object
            }
            (Some(Tag::Object), Some("mesh")) => Tag::Mesh,
            (Some(Tag::Object), Some("components")) => Tag::Components,
            (Some(Tag::Mesh), Some("vertices")) => Tag::Vertices,
            (Some(Tag::Mesh), Some("triangles")) => Tag::Triangles,
            (Some(Tag::Vertices), Some("vertex")) => {
                if let Some((id, object)) = current.as_mut() {
                    let mut a = attributes(&reader, &element, part)?;
                    let n = object.vertices.len();
                    let mut coordinate = |axis: &str| {
                        let text = a.remove(axis).ok_or_else(|| {
                            error(format!("{part}: object {id} vertex {n} has no {axis}"))
                        })?;
                        parse_number(&text).ok_or_else(|| {
                            error(format!(
                                "{part}: object {id} vertex {n}: bad number '{text}' for {axis}"
                            ))
                        })
                    };
                    let p = [coordinate("x")?, coordinate("y")?, coordinate("z")?];
                    object.vertices.push(p);
                }
                Tag::Other
            }
            (Some(Tag::Triangles), Some("triangle")) => {
                if let Some((id, object)) = current.as_mut() {
                    let mut a = attributes(&reader, &element, part)?;
                    let n = object.triangles.len();
                    let mut corner = |name: &str| {
                        let text = a.remove(name).ok_or_else(|| {
                            error(format!("{part}: object {id} triangle {n} has no {name}"))
                        })?;
                        text.trim().parse::<u32>().map_err(|_| {
                            error(format!(
                                "{part}: object {id} triangle {n}: bad vertex index '{text}' for {name}"
                            ))
                        })
                    };
                    let t = [corner("v1")?, corner("v2")?, corner("v3")?];
                    object.triangles.push(t);
                }
                Tag::Other
            }
            (Some(Tag::Components), Some("component")) => {
                let placement = placement(&reader, &element, part, part_index, names)?;
                if let Some((_, object)) = current.as_mut() {
                    object.components.push(placement);
                }
                Tag::Other
            }
            (Some(Tag::Build), Some("item")) => {
                let placement = placement(&reader, &element, part, part_index, names)?;
                model.build.push(placement);
                Tag::Other
            }
            _ => Tag::Other,
        };
        if empty {
            if tag == Tag::Object {
                finish_object(&mut current, &mut model, part, part_index)?;
            }
        } else {
            stack.push(tag);
        }
    }
    if !seen_model {
        return Err(error(format!("{part}: no <model> element")));
    }
    if !stack.is_empty() {
        return Err(error(format!("{part}: the XML ends inside an element")));
    }
    Ok(model)
}

/// Stores the object just closed, once its triangles are checked against its vertices.
fn finish_object(
    current: &mut Option<(u32, Object)>,
    model: &mut Model,
    part: &str,
    part_index: usize,
) -> Result<(), IoError> {
    let Some((id, object)) = current.take() else {
        return Ok(());
    };
    let n = object.vertices.len();
    if let Some((t, tri)) =
        object.triangles.iter().enumerate().find(|(_, tri)| tri.iter().any(|&v| v as usize >= n))
    {
        let v = tri.iter().copied().find(|&v| v as usize >= n).unwrap_or(tri[0]);
        let place = if part_index == 0 { String::new() } else { format!(" in {part}") };
        return Err(error(format!("object {id}{place} triangle {t} references vertex {v} of {n}")));
    }
    model.objects.insert(id, object);
    Ok(())
}

fn object_id(text: Option<String>, what: impl Fn() -> String) -> Result<u32, IoError> {
    let text = text.ok_or_else(|| error(format!("{} has no id", what())))?;
    text.trim().parse().map_err(|_| error(format!("{} has a bad id '{text}'", what())))
}

/// The `objectid`, `transform` and `p:path` of a `<component>` or `<item>`.
fn placement(
    reader: &NsReader<&[u8]>,
    element: &BytesStart,
    part: &str,
    part_index: usize,
    names: &mut PartNames,
) -> Result<Placement, IoError> {
    let mut a = attributes(reader, element, part)?;
    let what = || format!("{part}: a <{}>", element.local_name().as_ref());
    let id = object_id(a.remove("objectid"), what)?;
    let transform = match a.remove("transform") {
        Some(text) => Transform::parse(&text)
            .ok_or_else(|| error(format!("{part}: bad transform '{text}'")))?,
        None => Transform::IDENTITY,
    };
    let target_part = match a.remove("p:path") {
        Some(path) => names.index_of(part_name(&path)),
        None => part_index,
    };
    Ok(Placement { target: (target_part, id), transform })
}

/// The attributes of an element by local name, the production extension's `path` as
/// `p:path` whatever its prefix; other namespaced attributes are left out. Duplicates are
/// found here in linear time (quick-xml's own check compares every pair).
fn attributes(
    reader: &NsReader<&[u8]>,
    element: &BytesStart,
    part: &str,
) -> Result<HashMap<String, String>, IoError> {
    let mut out = HashMap::new();
    for attribute in element.attributes().with_checks(false) {
        let attribute = attribute.map_err(|e| error(format!("{part}: {e}")))?;
        let (namespace, local) = reader.resolver().resolve_attribute(attribute.key);
        let key = match namespace {
            ResolveResult::Unbound => local.as_ref().to_string(),
            ResolveResult::Bound(ns) if ns.0 == PRODUCTION_NS && local.as_ref() == "path" => {
                "p:path".to_string()
            }
            _ => continue,
        };
        let value = attribute_value(&attribute, part)?;
        if out.insert(key, value).is_some() {
            return Err(error(format!(
                "{part}: <{}> repeats the attribute {}",
                element.name().as_ref(),
                attribute.key.as_ref()
            )));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use std::io::Write;

    use zip::write::SimpleFileOptions;

    use super::*;

    const RELS: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<Relationships xmlns="http://schemas.openxmlformats.org/package/2006/relationships">
  <Relationship Target="/Metadata/thumbnail.png" Id="rel1" Type="http://schemas.openxmlformats.org/package/2006/relationships/metadata/thumbnail"/>
  <Relationship Target="/3D/3dmodel.model" Id="rel0" Type="http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel"/>
</Relationships>"#;

    fn package(parts: &[(&str, &str)]) -> Vec<u8> {
        let mut zip = zip::ZipWriter::new(Cursor::new(Vec::new()));
        let options =
            SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
        for (name, text) in parts {
            zip.start_file(*name, options).unwrap();
            zip.write_all(text.as_bytes()).unwrap();
        }
        zip.finish().unwrap().into_inner()
    }

    fn model(attributes: &str, resources: &str, build: &str) -> String {
        format!(
            r#"<?xml version="1.0" encoding="UTF-8"?>
<model xmlns="http://schemas.microsoft.com/3dmanufacturing/core/2015/02" xmlns:p="http://schemas.microsoft.com/3dmanufacturing/production/2015/06" {attributes}>
  <resources>{resources}</resources>
  <build>{build}</build>
</model>"#
        )
    }

    /// A tetrahedron with outward faces, as object `id`.
    fn tetra(id: u32) -> String {
        format!(
            r#"<object id="{id}" type="model"><mesh>
  <vertices>
    <vertex x="0" y="0" z="0"/><vertex x="1" y="0" z="0"/>
    <vertex x="0" y="2" z="0"/><vertex x="0" y="0" z="3"/>
  </vertices>
  <triangles>
    <triangle v1="0" v2="2" v3="1"/><triangle v1="0" v2="1" v3="3"/>
    <triangle v1="0" v2="3" v3="2"/><triangle v1="1" v2="2" v3="3" pid="1" p1="0"/>
  </triangles>
</mesh></object>"#
        )
    }

    const TETRA: [[f64; 3]; 4] = [[0., 0., 0.], [1., 0., 0.], [0., 2., 0.], [0., 0., 3.]];
    const TETRA_TRIANGLES: [[u32; 3]; 4] = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];

    fn read_model(model: &str) -> Result<LoadedMesh, IoError> {
        read(&package(&[("_rels/.rels", RELS), ("3D/3dmodel.model", model)]))
    }

    fn signed_volume(buffer: &MeshBuffer) -> f64 {
        buffer
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| buffer.vertices[i as usize]);
                (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                    + a[2] * (b[0] * c[1] - b[1] * c[0]))
                    / 6.0
            })
            .sum()
    }

    #[test]
    fn one_item_with_a_translation() {
        let mesh = read_model(&model(
            "",
            &tetra(1),
            r#"<item objectid="1" transform="1 0 0 0 1 0 0 0 1 10 20 30"/>"#,
        ))
        .unwrap();
        assert_eq!(mesh.format, Format::ThreeMf);
        assert_eq!(mesh.unit, None);
        assert_eq!(mesh.objects, 1);
        assert_eq!(mesh.buffer.vertices, TETRA.map(|p| [p[0] + 10.0, p[1] + 20.0, p[2] + 30.0]));
        assert_eq!(mesh.buffer.triangles, TETRA_TRIANGLES);
        assert!((signed_volume(&mesh.buffer) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn transforms_use_row_vectors_and_compose_component_then_item() {
        // Component: rotate 90 degrees about z (x -> y), then translate x by 5.
        // Item: scale x by 2, then translate z by 1.
        let resources = format!(
            r#"{}<object id="2"><components>
                 <component objectid="1" transform="0 1 0 -1 0 0 0 0 1 5 0 0"/>
               </components></object>"#,
            tetra(1)
        );
        let mesh = read_model(&model(
            "",
            &resources,
            r#"<item objectid="2" transform="2 0 0 0 1 0 0 0 1 0 0 1"/>"#,
        ))
        .unwrap();
        let expected = TETRA.map(|[x, y, z]| {
            let (x, y, z) = (-y + 5.0, x, z); // component
            [2.0 * x, y, z + 1.0] // item
        });
        assert_eq!(mesh.buffer.vertices, expected);
        assert_eq!(mesh.buffer.vertices[1], [10.0, 1.0, 1.0]);
        assert_eq!(mesh.buffer.triangles, TETRA_TRIANGLES);
        assert!((signed_volume(&mesh.buffer) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn mirroring_flips_triangles() {
        let mesh = read_model(&model(
            "",
            &tetra(1),
            r#"<item objectid="1" transform="-1 0 0 0 1 0 0 0 1 0 0 0"/>"#,
        ))
        .unwrap();
        assert_eq!(mesh.buffer.vertices[1], [-1.0, 0.0, 0.0]);
        assert_eq!(mesh.buffer.triangles, vec![[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]]);
        assert!((signed_volume(&mesh.buffer) - 1.0).abs() < 1e-12);

        // Two mirrors cancel: a mirrored component in a mirrored item keeps its order.
        let resources = format!(
            r#"{}<object id="2"><components>
                 <component objectid="1" transform="1 0 0 0 -1 0 0 0 1 0 0 0"/>
               </components></object>"#,
            tetra(1)
        );
        let mesh = read_model(&model(
            "",
            &resources,
            r#"<item objectid="2" transform="-1 0 0 0 1 0 0 0 1 0 0 0"/>"#,
        ))
        .unwrap();
        assert_eq!(mesh.buffer.triangles, TETRA_TRIANGLES);
        assert_eq!(mesh.buffer.vertices[2], [0.0, -2.0, 0.0]);
        assert!((signed_volume(&mesh.buffer) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn units_convert_to_millimetres() {
        for (unit, scale) in [
            ("micron", 0.001),
            ("millimeter", 1.0),
            ("centimeter", 10.0),
            ("inch", 25.4),
            ("foot", 304.8),
            ("meter", 1000.0),
        ] {
            let mesh = read_model(&model(
                &format!(r#"unit="{unit}""#),
                &tetra(1),
                r#"<item objectid="1" transform="1 0 0 0 1 0 0 0 1 1 0 0"/>"#,
            ))
            .unwrap();
            assert_eq!(mesh.unit.as_deref(), Some(unit));
            assert_eq!(mesh.buffer.vertices[3], [scale, 0.0, 3.0 * scale], "{unit}");
        }
        let err = read_model(&model(r#"unit="furlong""#, &tetra(1), r#"<item objectid="1"/>"#))
            .unwrap_err();
        assert_eq!(err.to_string(), "3MF: unknown unit 'furlong'");
    }

    #[test]
    fn only_build_items_are_emitted_each_time_they_appear() {
        let resources = format!(
            r#"{}{}<object id="3"><components><component objectid="1"/><component objectid="1" transform="1 0 0 0 1 0 0 0 1 0 0 10"/></components></object>"#,
            tetra(1),
            tetra(2)
        );
        let mesh = read_model(&model(
            "",
            &resources,
            r#"<item objectid="3"/><item objectid="3" transform="1 0 0 0 1 0 0 0 1 100 0 0"/>"#,
        ))
        .unwrap();
        // Object 2 is in no build item; object 1 only through object 3.
        assert_eq!(mesh.objects, 2);
        assert_eq!(mesh.buffer.vertices.len(), 16);
        assert_eq!(mesh.buffer.triangles.len(), 16);
        assert_eq!(mesh.buffer.vertices[7], [0.0, 0.0, 13.0]);
        assert_eq!(mesh.buffer.vertices[15], [100.0, 0.0, 13.0]);
        assert_eq!(mesh.buffer.triangles[15], [13, 14, 15]);
    }

    #[test]
    fn production_paths_reach_other_model_parts() {
        let root = model(
            "",
            r#"<object id="5"><components>
                 <component objectid="1" p:path="/3D/Objects/object_1.model" transform="1 0 0 0 1 0 0 0 1 0 0 7"/>
               </components></object>
               <object id="1"><mesh><vertices/><triangles/></mesh></object>"#,
            r#"<item objectid="5"/>"#,
        );
        let other = model("", &tetra(1), "");
        let bytes = package(&[
            ("_rels/.rels", RELS),
            ("3D/3dmodel.model", &root),
            ("3D/Objects/object_1.model", &other),
        ]);
        let mesh = read(&bytes).unwrap();
        assert_eq!(mesh.buffer.vertices, TETRA.map(|[x, y, z]| [x, y, z + 7.0]));
        assert_eq!(mesh.buffer.triangles, TETRA_TRIANGLES);

        let bytes = package(&[("_rels/.rels", RELS), ("3D/3dmodel.model", &root)]);
        assert_eq!(read(&bytes).unwrap_err().to_string(), "3MF: missing 3D/Objects/object_1.model");
    }

    #[test]
    fn root_part_comes_from_the_relationship_or_the_default_name() {
        let text = model("", &tetra(1), r#"<item objectid="1"/>"#);
        let rels = RELS.replace("/3D/3dmodel.model", "/3D/main.model");
        let mesh = read(&package(&[("_rels/.rels", &rels), ("3D/main.model", &text)])).unwrap();
        assert_eq!(mesh.buffer.triangles.len(), 4);
        let mesh = read(&package(&[("3D/3dmodel.model", &text)])).unwrap();
        assert_eq!(mesh.buffer.triangles.len(), 4);
        let mesh = read(&package(&[("_rels/.rels", RELS), ("3d/3DModel.model", &text)])).unwrap();
        assert_eq!(mesh.buffer.triangles.len(), 4);
        assert_eq!(
            read(&package(&[("_rels/.rels", RELS), ("3D/other.model", &text)]))
                .unwrap_err()
                .to_string(),
            "3MF: missing 3D/3dmodel.model"
        );
    }

    #[test]
    fn prefixed_core_namespace_and_foreign_elements() {
        let text = r#"<c:model xmlns:c="http://schemas.microsoft.com/3dmanufacturing/core/2015/02" xmlns:x="urn:other" unit="centimeter">
  <c:resources>
    <x:object id="1"><x:mesh/></x:object>
    <c:object id="1"><c:mesh><c:vertices><c:vertex x="1" y="2" z="3"/><c:vertex x="4" y="5" z="6"/><c:vertex x="7" y="8" z="9" x:x="100"/></c:vertices>
      <c:triangles><c:triangle v1="0" v2="1" v3="2"/></c:triangles></c:mesh></c:object>
  </c:resources>
  <c:build><c:item objectid="1"/></c:build>
</c:model>"#;
        let mesh = read_model(text).unwrap();
        assert_eq!(
            mesh.buffer.vertices,
            vec![[10.0, 20.0, 30.0], [40.0, 50.0, 60.0], [70.0, 80.0, 90.0]]
        );
        assert_eq!(mesh.unit.as_deref(), Some("centimeter"));
    }

    #[test]
    fn structural_errors() {
        let cases = [
            (
                model(
                    "",
                    &format!(
                        r#"{}<object id="2"><components><component objectid="3"/></components></object><object id="3"><components><component objectid="2"/></components></object>"#,
                        tetra(1)
                    ),
                    r#"<item objectid="2"/>"#,
                ),
                "3MF: component cycle through object 2",
            ),
            (
                model(
                    "",
                    r#"<object id="4"><components><component objectid="4"/></components></object>"#,
                    r#"<item objectid="4"/>"#,
                ),
                "3MF: component cycle through object 4",
            ),
            (
                model("", &tetra(1), r#"<item objectid="1"/><item objectid="7"/>"#),
                "3MF: build item 1 references unknown object 7",
            ),
            (
                model(
                    "",
                    r#"<object id="2"><components><component objectid="9"/></components></object>"#,
                    r#"<item objectid="2"/>"#,
                ),
                "3MF: component 0 of object 2 references unknown object 9",
            ),
            (
                model(
                    "",
                    &tetra(1).replace(r#"v3="3" pid"#, r#"v3="4" pid"#),
                    r#"<item objectid="1"/>"#,
                ),
                "3MF: object 1 triangle 3 references vertex 4 of 4",
            ),
            (
                model("", &tetra(1).replace(r#"y="2""#, r#"y="2,5""#), ""),
                "3MF: 3D/3dmodel.model: object 1 vertex 2: bad number '2,5' for y",
            ),
            (
                model("", &tetra(1).replace(r#"y="2""#, r#"y="INF""#), ""),
                "3MF: 3D/3dmodel.model: object 1 vertex 2: bad number 'INF' for y",
            ),
            (
                model(
                    "",
                    &tetra(1).replace(r#"v1="0" v2="2" v3="1""#, r#"v1="0" v2="-2" v3="1""#),
                    "",
                ),
                "3MF: 3D/3dmodel.model: object 1 triangle 0: bad vertex index '-2' for v2",
            ),
            (
                model(
                    "",
                    &tetra(1).replace(r#"<vertex x="1" y="0" z="0"/>"#, r#"<vertex x="1" y="0"/>"#),
                    "",
                ),
                "3MF: 3D/3dmodel.model: object 1 vertex 1 has no z",
            ),
            (
                model("", &tetra(1), r#"<item objectid="1" transform="1 0 0 0 1 0 0 0 1 0 0"/>"#),
                "3MF: 3D/3dmodel.model: bad transform '1 0 0 0 1 0 0 0 1 0 0'",
            ),
            (
                model("", &format!("{}{}", tetra(1), tetra(1)), ""),
                "3MF: 3D/3dmodel.model: duplicate object id 1",
            ),
            (
                model("", &tetra(1), r#"<item objectid="one"/>"#),
                "3MF: 3D/3dmodel.model: a <item> has a bad id 'one'",
            ),
            ("<resources/>".to_string(), "3MF: 3D/3dmodel.model: the root element is not <model>"),
            (
                model("", &tetra(1).replace(r#"x="1""#, r#"x="1" x="2""#), ""),
                "3MF: 3D/3dmodel.model: <vertex> repeats the attribute x",
            ),
            (
                model("", &tetra(1), "").replace("</model>", ""),
                "3MF: 3D/3dmodel.model: the XML ends inside an element",
            ),
        ];
        for (text, message) in cases {
            assert_eq!(read_model(&text).unwrap_err().to_string(), message);
        }
    }

    #[test]
    fn malformed_xml_is_an_error_with_its_position() {
        let err = read_model(&model("", "<object id=\"1\"><mesh></object>", "")).unwrap_err();
        let text = err.to_string();
        assert!(text.starts_with("3MF: 3D/3dmodel.model: XML error at byte "), "{text}");
        assert!(!text.contains('\n'), "{text}");
    }

    #[test]
    fn damaged_packages_never_panic() {
        let root = model(
            "unit=\"inch\"",
            &format!(
                r#"{}<object id="2"><components><component objectid="1" p:path="/3D/o.model" transform="1 0 0 0 1 0 0 0 1 1 2 3"/></components></object>"#,
                tetra(1)
            ),
            r#"<item objectid="2" transform="-1 0 0 0 1 0 0 0 1 0 0 0"/>"#,
        );
        let bytes = package(&[
            ("_rels/.rels", RELS),
            ("3D/3dmodel.model", &root),
            ("3D/o.model", &model("", &tetra(1), "")),
        ]);
        assert_eq!(read(&bytes).unwrap().buffer.triangles.len(), 4);
        // A zip is found from its end: no prefix but the whole reads.
        assert_eq!(crate::read_damaged(&bytes, Format::ThreeMf), 1);
    }

    #[test]
    fn not_a_zip() {
        let err = read(b"solid x\nendsolid x\n").unwrap_err();
        assert!(err.to_string().starts_with("3MF: not a zip archive ("), "{err}");
    }

    #[test]
    fn instancing_beyond_the_expansion_limit_is_refused() {
        // Each level doubles the one below: 2^30 instances of a tetrahedron.
        let mut resources = tetra(1);
        for level in 2..=31 {
            resources.push_str(&format!(
                r#"<object id="{level}"><components><component objectid="{0}"/><component objectid="{0}"/></components></object>"#,
                level - 1
            ));
        }
        let bytes = package(&[
            ("_rels/.rels", RELS),
            ("3D/3dmodel.model", &model("", &resources, r#"<item objectid="31"/>"#)),
        ]);
        let err = read(&bytes).unwrap_err();
        assert_eq!(
            err.to_string(),
            format!(
                "3MF: the build expands to {} vertices, more than the {} allowed for a file of {} bytes",
                4u64 << 30,
                1 << 22,
                bytes.len()
            )
        );
    }

    #[test]
    fn parts_sharing_their_data_cannot_inflate_without_bound() {
        // Entries that share one compressed stream (a zip bomb): each is a valid model part
        // of several megabytes that deflate squeezed into a few kilobytes.
        let padding = " ".repeat(8 << 20);
        let big = format!("{}{padding}", model("", &tetra(1), ""));
        let mut components = String::new();
        for i in 0..8 {
            components
                .push_str(&format!(r#"<component objectid="1" p:path="/3D/copy{i}.model"/>"#));
        }
        let root = model(
            "",
            &format!(r#"<object id="9"><components>{components}</components></object>"#),
            r#"<item objectid="9"/>"#,
        );
        let mut zip = zip::ZipWriter::new(Cursor::new(Vec::new()));
        let options =
            SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
        for (name, text) in
            [("_rels/.rels", RELS), ("3D/3dmodel.model", &root), ("3D/copy0.model", &big)]
        {
            zip.start_file(name, options).unwrap();
            zip.write_all(text.as_bytes()).unwrap();
        }
        for i in 1..8 {
            zip.shallow_copy_file("3D/copy0.model", &format!("3D/copy{i}.model")).unwrap();
        }
        let bytes = zip.finish().unwrap().into_inner();
        assert!(bytes.len() < 64 << 10, "{}", bytes.len());
        let err = read(&bytes).unwrap_err();
        assert!(
            err.to_string().ends_with("inflates beyond 1100 times the size of the package"),
            "{err}"
        );
    }

    #[test]
    fn transform_algebra() {
        let a = Transform::parse("0 1 0 -1 0 0 0 0 1 5 0 0").unwrap();
        let b = Transform::parse(" 2 0 0\n0 1 0\t0 0 1 0 0 1 ").unwrap();
        let p = [1.0, 2.0, 3.0];
        assert_eq!(a.apply(p), [3.0, 1.0, 3.0]);
        assert_eq!(a.then(&b).apply(p), b.apply(a.apply(p)));
        assert_eq!(a.determinant(), 1.0);
        assert_eq!(b.determinant(), 2.0);
        assert_eq!(Transform::parse("1 0 0 0 1 0 0 0 1 0 0 0 0"), None);
        assert_eq!(Transform::parse("1 0 0 0 1 0 0 0 1 0 0 nan"), None);
    }
}
