//! PLY: ASCII, `binary_little_endian` and `binary_big_endian`.
//!
//! Reads the `x`, `y`, `z` properties of the `vertex` element (any scalar type), the
//! `vertex_indices` (or `vertex_index`) list of the `face` element, polygons triangulated as
//! fans, and the `vertex_indices` list of a `tristrips` element (`-1` restarts a strip; every
//! odd triangle of a strip is flipped to keep the orientation; triangles with a repeated
//! vertex are skipped). Every other element and property is skipped.

use dexmorph::MeshBuffer;

use crate::{Format, IoError, LoadedMesh};

pub(crate) fn read(bytes: &[u8]) -> Result<LoadedMesh, IoError> {
    let (header, data_start) = parse_header(bytes)?;
    let body = &bytes[data_start..];
    let mut data = match header.encoding {
        Encoding::Ascii => Data::Ascii { text: body, pos: 0 },
        Encoding::Binary { big_endian } => Data::Binary { bytes: body, pos: 0, big_endian },
    };
    let vertex_count = header.elements.iter().find(|e| e.name == "vertex").map_or(0, |e| e.count);
    let mut buffer = MeshBuffer::default();
    for element in &header.elements {
        check_fits(element, &data)?;
        match element.name.as_str() {
            "vertex" => read_vertices(element, &mut data, &mut buffer.vertices)?,
            "face" => read_faces(element, &mut data, vertex_count, &mut buffer.triangles)?,
            "tristrips" => read_strips(element, &mut data, vertex_count, &mut buffer.triangles)?,
            _ => skip_element(element, &mut data)?,
        }
    }
    Ok(LoadedMesh { buffer, format: Format::Ply, unit: None, objects: 1 })
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Encoding {
    Ascii,
    Binary { big_endian: bool },
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn from_name(name: &str) -> Option<Scalar> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    fn is_integer(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Kind {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

#[derive(Debug, Clone, PartialEq)]
struct Property {
    name: String,
    kind: Kind,
}

#[derive(Debug, Clone, PartialEq)]
struct Element {
    name: String,
    count: u64,
    properties: Vec<Property>,
}

impl Element {
    /// The least number of bytes (binary) or words (ASCII) one row takes.
    fn min_row_size(&self, binary: bool) -> u64 {
        self.properties
            .iter()
            .map(|p| match (&p.kind, binary) {
                (_, false) => 1,
                (Kind::Scalar(s), true) => s.size() as u64,
                (Kind::List { count, .. }, true) => count.size() as u64,
            })
            .sum()
    }

    fn scalar_index(&self, name: &str) -> Result<usize, IoError> {
        let i = self.properties.iter().position(|p| p.name == name).ok_or_else(|| {
            IoError::Ply(format!("element '{}' has no '{name}' property", self.name))
        })?;
        match self.properties[i].kind {
            Kind::Scalar(_) => Ok(i),
            Kind::List { .. } => Err(IoError::Ply(format!(
                "property '{name}' of element '{}' is a list, expected a number",
                self.name
            ))),
        }
    }

    fn index_list(&self) -> Result<usize, IoError> {
        let i = self
            .properties
            .iter()
            .position(|p| p.name == "vertex_indices" || p.name == "vertex_index")
            .ok_or_else(|| {
                IoError::Ply(format!("element '{}' has no 'vertex_indices' list", self.name))
            })?;
        match self.properties[i].kind {
            Kind::List { item, .. } if item.is_integer() => Ok(i),
            _ => Err(IoError::Ply(format!(
                "property '{}' of element '{}' must be a list of integers",
                self.properties[i].name, self.name
            ))),
        }
    }
}

fn next_word<'a>(text: &'a [u8], pos: &mut usize) -> Result<&'a [u8], DataError> {
    while text.get(*pos).is_some_and(u8::is_ascii_whitespace) {
        *pos += 1;
    }
    let start = *pos;
    while text.get(*pos).is_some_and(|b| !b.is_ascii_whitespace()) {
        *pos += 1;
    }
    if start == *pos {
        Err(DataError::End)
    } else {
        Ok(&text[start..*pos])
    }
}

fn parse_word(word: &[u8]) -> Result<f64, DataError> {
    std::str::from_utf8(word)
        .ok()
        .and_then(|w| w.parse().ok())
        .ok_or_else(|| DataError::Bad(String::from_utf8_lossy(word).into_owned()))
}

struct Header {
    encoding: Encoding,
    elements: Vec<Element>,
}

/// Parses the header; returns it and the offset where the data starts.
fn parse_header(bytes: &[u8]) -> Result<(Header, usize), IoError> {
    let mut pos = 0;
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    let mut number = 0;
    loop {
        let Some(length) = bytes[pos..].iter().position(|&b| b == b'\n') else {
            return Err(IoError::Ply(if number == 0 {
                "not a PLY file (no 'ply' line)".into()
            } else {
                "the header has no 'end_header' line".into()
            }));
        };
        let raw = &bytes[pos..pos + length];
        pos += length + 1;
        number += 1;
        let raw = raw.strip_suffix(b"\r").unwrap_or(raw);
        let line = std::str::from_utf8(raw)
            .map_err(|_| IoError::Ply(format!("header line {number} is not text")))?;
        let bad = |what: &str| IoError::Ply(format!("header line {number}: {what}: '{line}'"));
        let words: Vec<&str> = line.split_ascii_whitespace().collect();
        if number == 1 {
            if words != ["ply"] {
                return Err(IoError::Ply("not a PLY file (no 'ply' line)".into()));
            }
            continue;
        }
        match words.as_slice() {
            [] => {}
            ["comment" | "obj_info", ..] => {}
            ["format", format, _version] => {
                encoding = Some(match *format {
                    "ascii" => Encoding::Ascii,
                    "binary_little_endian" => Encoding::Binary { big_endian: false },
                    "binary_big_endian" => Encoding::Binary { big_endian: true },
                    _ => return Err(bad("unknown format")),
                });
            }
            ["element", name, count] => {
                let count = count.parse().map_err(|_| bad("bad element count"))?;
                elements.push(Element { name: (*name).to_string(), count, properties: Vec::new() });
            }
            ["property", "list", count, item, name] => {
                let count = Scalar::from_name(count).ok_or_else(|| bad("unknown type"))?;
                let item = Scalar::from_name(item).ok_or_else(|| bad("unknown type"))?;
                if !count.is_integer() {
                    return Err(bad("a list length must have an integer type"));
                }
                push_property(&mut elements, name, Kind::List { count, item })
                    .ok_or_else(|| bad("property before any element"))?;
            }
            ["property", scalar, name] => {
                let scalar = Scalar::from_name(scalar).ok_or_else(|| bad("unknown type"))?;
                push_property(&mut elements, name, Kind::Scalar(scalar))
                    .ok_or_else(|| bad("property before any element"))?;
            }
            ["end_header"] => break,
            _ => return Err(bad("unexpected header line")),
        }
    }
    let encoding =
        encoding.ok_or_else(|| IoError::Ply("the header has no 'format' line".into()))?;
    let mut names = std::collections::HashSet::new();
    for element in &elements {
        if !names.insert(element.name.as_str()) {
            return Err(IoError::Ply(format!(
                "the header declares element '{}' twice",
                element.name
            )));
        }
    }
    Ok((Header { encoding, elements }, pos))
}

fn push_property(elements: &mut [Element], name: &str, kind: Kind) -> Option<()> {
    elements.last_mut()?.properties.push(Property { name: name.to_string(), kind });
    Some(())
}

/// Rejects an element whose declared rows cannot fit in what is left of the file, before
/// anything is allocated for them.
fn check_fits(element: &Element, data: &Data) -> Result<(), IoError> {
    let binary = matches!(data, Data::Binary { .. });
    let needed = element.count.saturating_mul(element.min_row_size(binary));
    let left = data.remaining() as u64;
    if needed > left {
        let unit = if binary { "bytes" } else { "values" };
        return Err(IoError::Ply(format!(
            "truncated: element '{}' declares {} rows, at least {needed} {unit}, but only {left} bytes are left",
            element.name, element.count
        )));
    }
    Ok(())
}

enum DataError {
    End,
    Bad(String),
}

enum Data<'a> {
    Ascii { text: &'a [u8], pos: usize },
    Binary { bytes: &'a [u8], pos: usize, big_endian: bool },
}

impl Data<'_> {
    fn remaining(&self) -> usize {
        match self {
            Data::Ascii { text, pos } => text.len() - pos,
            Data::Binary { bytes, pos, .. } => bytes.len() - pos,
        }
    }

    /// The next value as a float, whatever its type.
    fn float(&mut self, scalar: Scalar) -> Result<f64, DataError> {
        match self {
            Data::Ascii { text, pos } => {
                let word = next_word(text, pos)?;
                parse_word(word)
            }
            Data::Binary { bytes, pos, big_endian } => {
                let size = scalar.size();
                let raw = bytes.get(*pos..*pos + size).ok_or(DataError::End)?;
                *pos += size;
                let mut b = [0u8; 8];
                b[..size].copy_from_slice(raw);
                if *big_endian {
                    b[..size].reverse();
                }
                Ok(match scalar {
                    Scalar::I8 => f64::from(b[0] as i8),
                    Scalar::U8 => f64::from(b[0]),
                    Scalar::I16 => f64::from(i16::from_le_bytes([b[0], b[1]])),
                    Scalar::U16 => f64::from(u16::from_le_bytes([b[0], b[1]])),
                    Scalar::I32 => f64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                    Scalar::U32 => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                    Scalar::F32 => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                    Scalar::F64 => f64::from_le_bytes(b),
                })
            }
        }
    }

    /// The next value as an integer (list lengths, vertex indices). Every PLY integer type
    /// fits in an `f64` exactly, so this goes through [`Data::float`]; a value with a fraction
    /// is an error.
    fn integer(&mut self, scalar: Scalar) -> Result<i64, DataError> {
        let start = self.position();
        let value = self.float(scalar)?;
        if value.fract() == 0.0 && value.abs() <= 2f64.powi(53) {
            Ok(value as i64)
        } else {
            Err(DataError::Bad(self.word_from(start)))
        }
    }

    fn position(&self) -> usize {
        match self {
            Data::Ascii { pos, .. } | Data::Binary { pos, .. } => *pos,
        }
    }

    /// The text of the value read since `start`, for an error message.
    fn word_from(&self, start: usize) -> String {
        match self {
            Data::Ascii { text, pos } => {
                String::from_utf8_lossy(&text[start..*pos]).trim().to_string()
            }
            Data::Binary { bytes, pos, .. } => format!("{:02x?}", &bytes[start..*pos]),
        }
    }

    /// Skips `count` values of type `scalar`, checking first that they fit.
    fn skip(&mut self, scalar: Scalar, count: u64) -> Result<(), DataError> {
        match self {
            Data::Binary { bytes, pos, .. } => {
                let size = count.saturating_mul(scalar.size() as u64);
                if size > (bytes.len() - *pos) as u64 {
                    return Err(DataError::End);
                }
                *pos += size as usize;
                Ok(())
            }
            Data::Ascii { .. } => (0..count).try_for_each(|_| self.float(scalar).map(drop)),
        }
    }
}

/// Reads rows of one element, giving each row's values to `row` as a reader.
struct Rows<'e> {
    element: &'e Element,
    row: u64,
}

impl Rows<'_> {
    fn error(&self, err: DataError) -> IoError {
        match err {
            DataError::End => IoError::Ply(format!(
                "truncated: the data ends in row {} of element '{}' ({} rows declared)",
                self.row, self.element.name, self.element.count
            )),
            DataError::Bad(word) => IoError::Ply(format!(
                "bad number '{word}' in row {} of element '{}'",
                self.row, self.element.name
            )),
        }
    }

    /// Reads the length of a list property, checking that it is not negative and fits.
    fn list_length(&self, data: &mut Data, count: Scalar, item: Scalar) -> Result<u64, IoError> {
        let n = data.integer(count).map_err(|e| self.error(e))?;
        let length = u64::try_from(n).map_err(|_| {
            IoError::Ply(format!(
                "negative list length {n} in row {} of element '{}'",
                self.row, self.element.name
            ))
        })?;
        let per_item = match data {
            Data::Binary { .. } => item.size() as u64,
            Data::Ascii { .. } => 1,
        };
        if length.saturating_mul(per_item) > data.remaining() as u64 {
            return Err(self.error(DataError::End));
        }
        Ok(length)
    }

    fn skip_property(&self, data: &mut Data, kind: &Kind) -> Result<(), IoError> {
        match *kind {
            Kind::Scalar(s) => data.skip(s, 1).map_err(|e| self.error(e)),
            Kind::List { count, item } => {
                let length = self.list_length(data, count, item)?;
                data.skip(item, length).map_err(|e| self.error(e))
            }
        }
    }

    /// Reads the integer list at `index`, skipping every other property of the row.
    fn read_list(&self, data: &mut Data, index: usize, out: &mut Vec<i64>) -> Result<(), IoError> {
        out.clear();
        for (p, property) in self.element.properties.iter().enumerate() {
            match property.kind {
                Kind::List { count, item } if p == index => {
                    let length = self.list_length(data, count, item)?;
                    for _ in 0..length {
                        out.push(data.integer(item).map_err(|e| self.error(e))?);
                    }
                }
                ref kind => self.skip_property(data, kind)?,
            }
        }
        Ok(())
    }
}

fn read_vertices(
    element: &Element,
    data: &mut Data,
    vertices: &mut Vec<[f64; 3]>,
) -> Result<(), IoError> {
    let axes = [element.scalar_index("x")?, element.scalar_index("y")?, element.scalar_index("z")?];
    // `check_fits` bounds the count by the bytes left.
    vertices.reserve(element.count as usize);
    let mut rows = Rows { element, row: 0 };
    for row in 0..element.count {
        rows.row = row;
        let mut position = [0.0; 3];
        for (p, property) in element.properties.iter().enumerate() {
            match (axes.iter().position(|&a| a == p), &property.kind) {
                (Some(axis), Kind::Scalar(s)) => {
                    position[axis] = data.float(*s).map_err(|e| rows.error(e))?;
                }
                (_, kind) => rows.skip_property(data, kind)?,
            }
        }
        vertices.push(position);
    }
    Ok(())
}

fn check_index(what: &str, row: u64, index: i64, vertex_count: u64) -> Result<u32, IoError> {
    u32::try_from(index).ok().filter(|&i| u64::from(i) < vertex_count).ok_or_else(|| {
        IoError::Ply(format!("{what} {row} references vertex {index} of {vertex_count}"))
    })
}

fn read_faces(
    element: &Element,
    data: &mut Data,
    vertex_count: u64,
    triangles: &mut Vec<[u32; 3]>,
) -> Result<(), IoError> {
    let list = element.index_list()?;
    let mut rows = Rows { element, row: 0 };
    let mut corners = Vec::new();
    let mut face = Vec::new();
    for row in 0..element.count {
        rows.row = row;
        rows.read_list(data, list, &mut corners)?;
        if corners.len() < 3 {
            return Err(IoError::Ply(format!(
                "face {row} has {} vertices, a face needs at least 3",
                corners.len()
            )));
        }
        face.clear();
        for &c in &corners {
            face.push(check_index("face", row, c, vertex_count)?);
        }
        for pair in face[1..].windows(2) {
            triangles.push([face[0], pair[0], pair[1]]);
        }
    }
    Ok(())
}

fn read_strips(
    element: &Element,
    data: &mut Data,
    vertex_count: u64,
    triangles: &mut Vec<[u32; 3]>,
) -> Result<(), IoError> {
    let list = element.index_list()?;
    let mut rows = Rows { element, row: 0 };
    let mut indices = Vec::new();
    for row in 0..element.count {
        rows.row = row;
        rows.read_list(data, list, &mut indices)?;
        let mut strip: Vec<u32> = Vec::new();
        for &i in indices.iter().chain([-1].iter()) {
            if i == -1 {
                decode_strip(&strip, triangles);
                strip.clear();
            } else {
                strip.push(check_index("tristrip", row, i, vertex_count)?);
            }
        }
    }
    Ok(())
}

/// Triangles of one strip `v0 v1 v2 v3 ...`: `(v0,v1,v2)`, `(v2,v1,v3)`, `(v2,v3,v4)`, ...
/// (every odd one flipped), skipping those with a repeated vertex.
fn decode_strip(strip: &[u32], triangles: &mut Vec<[u32; 3]>) {
    for (i, w) in strip.windows(3).enumerate() {
        let t = if i % 2 == 0 { [w[0], w[1], w[2]] } else { [w[1], w[0], w[2]] };
        if t[0] != t[1] && t[1] != t[2] && t[0] != t[2] {
            triangles.push(t);
        }
    }
}

fn skip_element(element: &Element, data: &mut Data) -> Result<(), IoError> {
    if element.properties.is_empty() {
        return Ok(());
    }
    let mut rows = Rows { element, row: 0 };
    for row in 0..element.count {
        rows.row = row;
        for property in &element.properties {
            rows.skip_property(data, &property.kind)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ply(bytes: &[u8]) -> Result<LoadedMesh, IoError> {
        read(bytes)
    }

    const SQUARE_PYRAMID: &str = "ply\nformat ascii 1.0\ncomment made by hand\n\
        element vertex 5\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\n\
        element face 2\nproperty list uchar int vertex_indices\nproperty int flags\n\
        end_header\n\
        0 0 0 255\n1 0 0 0\n1 1 0 0\n0 1 0.5 7\n0.5 0.5 -2.25 1\n\
        4 0 3 2 1 9\n3 0 1 4 9\n";

    #[test]
    fn ascii_reads_vertices_and_fans() {
        let mesh = ply(SQUARE_PYRAMID.as_bytes()).unwrap();
        assert_eq!(mesh.format, Format::Ply);
        assert_eq!(mesh.objects, 1);
        assert_eq!(
            mesh.buffer.vertices,
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.5],
                [0.5, 0.5, -2.25],
            ]
        );
        assert_eq!(mesh.buffer.triangles, vec![[0, 3, 2], [0, 2, 1], [0, 1, 4]]);
    }

    #[test]
    fn crlf_header_and_vertex_index_name() {
        let text = "ply\r\nformat ascii 1.0\r\nelement vertex 3\r\nproperty double x\r\nproperty double y\r\n\
                    property double z\r\nelement face 1\r\nproperty list uint8 uint32 vertex_index\r\nend_header\r\n\
                    1 2 3\r\n4 5 6\r\n7 8 9\r\n3 2 1 0\r\n";
        let mesh = ply(text.as_bytes()).unwrap();
        assert_eq!(mesh.buffer.triangles, vec![[2, 1, 0]]);
        assert_eq!(mesh.buffer.vertices[2], [7.0, 8.0, 9.0]);
    }

    /// A binary PLY: the header, then the body built by `body` with the file's byte order.
    fn binary(big_endian: bool, header: &str, body: impl FnOnce(&mut Body)) -> Vec<u8> {
        let format = if big_endian { "binary_big_endian" } else { "binary_little_endian" };
        let mut b = Body {
            bytes: format!("ply\nformat {format} 1.0\n{header}end_header\n").into_bytes(),
            big_endian,
        };
        body(&mut b);
        b.bytes
    }

    struct Body {
        bytes: Vec<u8>,
        big_endian: bool,
    }

    impl Body {
        fn put(&mut self, le: &[u8]) {
            let mut v = le.to_vec();
            if self.big_endian {
                v.reverse();
            }
            self.bytes.extend_from_slice(&v);
        }
        fn f32(&mut self, v: f32) {
            self.put(&v.to_le_bytes());
        }
        fn f64(&mut self, v: f64) {
            self.put(&v.to_le_bytes());
        }
        fn i32(&mut self, v: i32) {
            self.put(&v.to_le_bytes());
        }
        fn u32(&mut self, v: u32) {
            self.put(&v.to_le_bytes());
        }
        fn i16(&mut self, v: i16) {
            self.put(&v.to_le_bytes());
        }
        fn u8(&mut self, v: u8) {
            self.bytes.push(v);
        }
    }

    const TETRA: [[f32; 3]; 4] =
        [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.5, 0.0], [0.0, 0.0, -2.5]];
    const TETRA_FACES: [[i32; 3]; 4] = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];

    fn binary_tetra(big_endian: bool) -> Vec<u8> {
        // A list property on an element before the faces, and on the faces themselves,
        // must be skipped by their sizes.
        let header = "element vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
                      property uchar alpha\n\
                      element material 2\nproperty list ushort double weights\nproperty short id\n\
                      element face 4\nproperty list uchar int vertex_indices\n\
                      property list uchar float texcoord\nproperty uint flags\n";
        binary(big_endian, header, |b| {
            for v in TETRA {
                v.iter().for_each(|&c| b.f32(c));
                b.u8(200);
            }
            b.put(&2u16.to_le_bytes());
            b.f64(0.5);
            b.f64(1.5);
            b.i16(-3);
            b.put(&0u16.to_le_bytes());
            b.i16(4);
            for f in TETRA_FACES {
                b.u8(3);
                f.iter().for_each(|&i| b.i32(i));
                b.u8(2);
                b.f32(0.25);
                b.f32(0.75);
                b.u32(0xdead_beef);
            }
        })
    }

    fn tetra_vertices() -> Vec<[f64; 3]> {
        TETRA.iter().map(|v| v.map(f64::from)).collect()
    }

    #[test]
    fn binary_little_endian_skips_other_elements_and_lists() {
        let mesh = ply(&binary_tetra(false)).unwrap();
        assert_eq!(mesh.buffer.vertices, tetra_vertices());
        assert_eq!(mesh.buffer.triangles, vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]);
    }

    #[test]
    fn binary_big_endian_gives_the_same_mesh() {
        let little = ply(&binary_tetra(false)).unwrap();
        let big = ply(&binary_tetra(true)).unwrap();
        assert_ne!(binary_tetra(false), binary_tetra(true));
        assert_eq!(little, big);
    }

    #[test]
    fn integer_coordinates_and_index_types() {
        let header = "element vertex 3\nproperty uchar x\nproperty short y\nproperty int z\n\
                      element face 1\nproperty list uint short vertex_indices\n";
        let bytes = binary(true, header, |b| {
            for (x, y, z) in [(255u8, -7i16, 100_000i32), (0, 1, 2), (3, 4, 5)] {
                b.u8(x);
                b.i16(y);
                b.i32(z);
            }
            b.u32(3);
            [2i16, 0, 1].iter().for_each(|&i| b.i16(i));
        });
        let mesh = ply(&bytes).unwrap();
        assert_eq!(
            mesh.buffer.vertices,
            vec![[255.0, -7.0, 100_000.0], [0.0, 1.0, 2.0], [3.0, 4.0, 5.0]]
        );
        assert_eq!(mesh.buffer.triangles, vec![[2, 0, 1]]);
    }

    #[test]
    fn strips_alternate_orientation_restart_and_skip_degenerates() {
        let text = "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\n\
                    element tristrips 1\nproperty list int int vertex_indices\nend_header\n\
                    0 0 0\n0 0 0\n0 0 0\n0 0 0\n0 0 0\n0 0 0\n0 0 0\n0 0 0\n\
                    12 0 1 2 3 4 -1 5 6 7 7 6 5\n";
        let mesh = ply(text.as_bytes()).unwrap();
        // Strip 0 1 2 3 4: (0,1,2) (2,1,3) (2,3,4). Strip 5 6 7 7 6 5: (5,6,7), then
        // (6,7,7) (7,7,6) (7,6,5)->flipped (6,7,5)... degenerate ones dropped.
        assert_eq!(
            mesh.buffer.triangles,
            vec![[0, 1, 2], [2, 1, 3], [2, 3, 4], [5, 6, 7], [6, 7, 5]]
        );
    }

    #[test]
    fn binary_strips() {
        let header = "element vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
                      element tristrips 2\nproperty list int int vertex_indices\n";
        let bytes = binary(false, header, |b| {
            for v in TETRA {
                v.iter().for_each(|&c| b.f32(c));
            }
            b.i32(4);
            [3, 2, 1, 0].iter().for_each(|&i| b.i32(i));
            b.i32(5);
            [0, 1, -1, 1, 2].iter().for_each(|&i| b.i32(i));
        });
        let mesh = ply(&bytes).unwrap();
        assert_eq!(mesh.buffer.triangles, vec![[3, 2, 1], [1, 2, 0]]);
    }

    #[test]
    fn index_out_of_range_names_face_and_index() {
        let text = SQUARE_PYRAMID.replace("3 0 1 4 9", "3 0 1 99 9");
        assert_eq!(
            ply(text.as_bytes()).unwrap_err().to_string(),
            "PLY: face 1 references vertex 99 of 5"
        );
        let text = SQUARE_PYRAMID.replace("3 0 1 4 9", "3 0 -1 4 9");
        assert_eq!(
            ply(text.as_bytes()).unwrap_err().to_string(),
            "PLY: face 1 references vertex -1 of 5"
        );
        let text = SQUARE_PYRAMID.replace("3 0 1 4 9", "2 0 1 9");
        assert_eq!(
            ply(text.as_bytes()).unwrap_err().to_string(),
            "PLY: face 1 has 2 vertices, a face needs at least 3"
        );
    }

    #[test]
    fn huge_counts_fail_before_allocating() {
        let header =
            "element vertex 4000000000\nproperty float x\nproperty float y\nproperty float z\n";
        let bytes = binary(false, header, |b| b.f32(1.0));
        assert_eq!(
            ply(&bytes).unwrap_err().to_string(),
            "PLY: truncated: element 'vertex' declares 4000000000 rows, at least 48000000000 bytes, but only 4 bytes are left"
        );
        let header = "element vertex 0\nproperty float x\nproperty float y\nproperty float z\n\
                      element face 1\nproperty list uint int vertex_indices\n";
        let bytes = binary(false, header, |b| b.u32(u32::MAX));
        assert_eq!(
            ply(&bytes).unwrap_err().to_string(),
            "PLY: truncated: the data ends in row 0 of element 'face' (1 rows declared)"
        );
        // An element without properties takes no bytes, however many rows it declares.
        let header = "element nothing 4000000000\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\n";
        assert_eq!(ply(&binary(false, header, |_| {})).unwrap().buffer, MeshBuffer::default());
    }

    #[test]
    fn damaged_files_never_panic() {
        // The binary file is all used, so only the whole of it reads.
        assert_eq!(crate::read_damaged(&binary_tetra(false), Format::Ply), 1);
        assert_eq!(crate::read_damaged(&binary_tetra(true), Format::Ply), 1);
        // ASCII prefixes read once the last index of the last face is complete: the final
        // "9" (flags) and the newline.
        assert_eq!(crate::read_damaged(SQUARE_PYRAMID.as_bytes(), Format::Ply), 2);
    }

    #[test]
    fn truncated_data_is_an_error() {
        let full = binary_tetra(false);
        let err = ply(&full[..full.len() - 3]).unwrap_err();
        assert_eq!(
            err.to_string(),
            "PLY: truncated: the data ends in row 3 of element 'face' (4 rows declared)"
        );
        let cut = &SQUARE_PYRAMID[..SQUARE_PYRAMID.len() - 4];
        assert_eq!(
            ply(cut.as_bytes()).unwrap_err().to_string(),
            "PLY: truncated: the data ends in row 1 of element 'face' (2 rows declared)"
        );
    }

    #[test]
    fn header_errors() {
        let cases = [
            ("solid x\n", "PLY: not a PLY file (no 'ply' line)"),
            ("ply\nformat ascii 1.0\nelement vertex 1\n", "PLY: the header has no 'end_header' line"),
            ("ply\nelement vertex 0\nend_header\n", "PLY: the header has no 'format' line"),
            ("ply\nformat ascii 1.0\nproperty float x\nend_header\n", "PLY: header line 3: property before any element: 'property float x'"),
            ("ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n", "PLY: header line 4: unknown type: 'property quad x'"),
            ("ply\nformat ascii 1.0\nelement vertex -1\nend_header\n", "PLY: header line 3: bad element count: 'element vertex -1'"),
            ("ply\nformat ascii 1.0\nelement face 1\nproperty list float int vertex_indices\nend_header\n", "PLY: header line 4: a list length must have an integer type: 'property list float int vertex_indices'"),
            ("ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nend_header\n", "PLY: element 'vertex' has no 'z' property"),
            ("ply\nformat ascii 1.0\nelement face 0\nproperty list uchar float vertex_indices\nend_header\n", "PLY: property 'vertex_indices' of element 'face' must be a list of integers"),
            ("ply\nformat ascii 1.0\nelement face 0\nend_header\n", "PLY: element 'face' has no 'vertex_indices' list"),
            ("ply\nformat ascii 1.0\nelement vertex 0\nelement vertex 0\nend_header\n", "PLY: the header declares element 'vertex' twice"),
            ("ply\nformat binary_middle_endian 1.0\nend_header\n", "PLY: header line 2: unknown format: 'format binary_middle_endian 1.0'"),
        ];
        for (text, message) in cases {
            assert_eq!(ply(text.as_bytes()).unwrap_err().to_string(), message, "{text}");
        }
    }

    #[test]
    fn bad_values_are_errors() {
        let text = SQUARE_PYRAMID.replace("1 1 0 0", "1 one 0 0");
        assert_eq!(
            ply(text.as_bytes()).unwrap_err().to_string(),
            "PLY: bad number 'one' in row 2 of element 'vertex'"
        );
        let text = SQUARE_PYRAMID.replace("3 0 1 4 9", "3 0 1.5 4 9");
        assert_eq!(
            ply(text.as_bytes()).unwrap_err().to_string(),
            "PLY: bad number '1.5' in row 1 of element 'face'"
        );
    }
}
