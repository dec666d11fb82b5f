//! Wavefront OBJ: vertex positions (`v`) and faces (`f`), nothing else.
//!
//! Faces take any of the forms `v`, `v/vt`, `v//vn`, `v/vt/vn`, with positive or negative
//! (relative) indices; polygons are triangulated as fans. Objects and groups (`o`, `g`) are
//! merged into one buffer and counted. Materials, texture coordinates, normals, lines, points
//! and free-form statements are ignored; no other file is opened.
//!
//! This is a small hand parser rather than `tobj`: with overflow checks on (debug and fuzz
//! builds) `tobj` 4 panics on some out-of-range texture indices (`f 1/-5 2/1 3/1` after a
//! `vt` line), and it turns two-vertex faces into degenerate triangles.

use std::borrow::Cow;

use dexmorph::MeshBuffer;

use crate::{Format, IoError, LoadedMesh};

pub(crate) fn read(bytes: &[u8]) -> Result<LoadedMesh, IoError> {
    let mut vertices: Vec<[f64; 3]> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    let mut objects = 0;
    let mut section_has_faces = false;
    // The largest vertex index referenced, with its line: forward references are allowed, so
    // the range is checked once every vertex is known.
    let mut largest: Option<(u32, usize)> = None;
    let mut corners: Vec<u32> = Vec::new();

    for (line_number, line) in logical_lines(bytes) {
        let error = |message: String| IoError::Obj { line: line_number, message };
        let content = match line.iter().position(|&b| b == b'#') {
            Some(hash) => &line[..hash],
            None => &line[..],
        };
        let mut words = content.split(u8::is_ascii_whitespace).filter(|w| !w.is_empty());
        match words.next() {
            Some(b"v") => {
                let mut coordinate = || -> Result<f64, IoError> {
                    let word =
                        words.next().ok_or_else(|| error("a vertex needs 3 coordinates".into()))?;
                    parse_number(word).ok_or_else(|| error(format!("bad number '{}'", lossy(word))))
                };
                let x = coordinate()?;
                let y = coordinate()?;
                let z = coordinate()?;
                vertices.push([x, y, z]);
            }
            Some(b"f") => {
                corners.clear();
                for word in words {
                    let index = resolve(word, vertices.len()).map_err(error)?;
                    if largest.is_none_or(|(i, _)| index > i) {
                        largest = Some((index, line_number));
                    }
                    corners.push(index);
                }
                if corners.len() < 3 {
                    return Err(error(format!(
                        "a face needs at least 3 vertices, this one has {}",
                        corners.len()
                    )));
                }
                for pair in corners[1..].windows(2) {
                    triangles.push([corners[0], pair[0], pair[1]]);
                }
                if !section_has_faces {
                    objects += 1;
                    section_has_faces = true;
                }
            }
            Some(b"o" | b"g") => section_has_faces = false,
            _ => {}
        }
    }

    if let Some((index, line)) = largest {
        if index as usize >= vertices.len() {
            return Err(IoError::Obj {
                line,
                message: format!(
                    "face references vertex {} but the file defines {}",
                    u64::from(index) + 1,
                    vertices.len()
                ),
            });
        }
    }
    Ok(LoadedMesh {
        buffer: MeshBuffer { vertices, triangles },
        format: Format::Obj,
        unit: None,
        objects,
    })
}

/// Lines with their 1-based numbers, a trailing `\r` removed and lines ending in a backslash
/// joined to the next one (the number is that of the first).
fn logical_lines(bytes: &[u8]) -> impl Iterator<Item = (usize, Cow<'_, [u8]>)> {
    let mut raw = bytes.split(|&b| b == b'\n').enumerate().peekable();
    std::iter::from_fn(move || {
        let (index, first) = raw.next()?;
        let mut line = Cow::Borrowed(strip_cr(first));
        while line.last() == Some(&b'\\') {
            let Some((_, next)) = raw.next() else { break };
            let joined = line.to_mut();
            joined.pop();
            joined.push(b' ');
            joined.extend_from_slice(strip_cr(next));
        }
        Some((index + 1, line))
    })
}

fn strip_cr(line: &[u8]) -> &[u8] {
    line.strip_suffix(b"\r").unwrap_or(line)
}

fn lossy(word: &[u8]) -> Cow<'_, str> {
    String::from_utf8_lossy(word)
}

fn parse_number(word: &[u8]) -> Option<f64> {
    std::str::from_utf8(word).ok()?.parse().ok()
}

/// The 0-based position index of a face corner `v`, `v/vt`, `v//vn` or `v/vt/vn`, given how
/// many vertices precede it (for negative indices).
fn resolve(word: &[u8], defined: usize) -> Result<u32, String> {
    let bad = || format!("bad face vertex '{}'", lossy(word));
    let mut parts = word.split(|&b| b == b'/');
    let position = parts.next().ok_or_else(bad)?;
    let mut others = 0;
    for part in parts {
        others += 1;
        if others > 2 || !(part.is_empty() || parse_integer(part).is_some()) {
            return Err(bad());
        }
    }
    let index = parse_integer(position).ok_or_else(bad)?;
    let resolved = match index {
        0 => return Err("vertex index 0 (OBJ indices start at 1)".into()),
        i if i > 0 => i - 1,
        i => {
            let r = defined as i64 + i;
            if r < 0 {
                return Err(format!(
                    "relative vertex index {i} but only {defined} vertices are defined before it"
                ));
            }
            r
        }
    };
    u32::try_from(resolved).map_err(|_| format!("vertex index {index} is too large"))
}

fn parse_integer(word: &[u8]) -> Option<i64> {
    std::str::from_utf8(word).ok()?.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obj(text: &str) -> Result<LoadedMesh, IoError> {
        read(text.as_bytes())
    }

    #[test]
    fn reads_positions_and_triangles() {
        let mesh = obj("# a triangle\nv 0 0 0\nv 1.5 0 0 1.0\nv 0 2 -3e-1 0.5 0.5 0.5\nf 1 2 3\n")
            .unwrap();
        assert_eq!(mesh.format, Format::Obj);
        assert_eq!(mesh.buffer.vertices, vec![[0.0, 0.0, 0.0], [1.5, 0.0, 0.0], [0.0, 2.0, -0.3]]);
        assert_eq!(mesh.buffer.triangles, vec![[0, 1, 2]]);
        assert_eq!(mesh.objects, 1);
    }

    #[test]
    fn polygons_become_fans() {
        let mesh =
            obj("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv -1 1 0\nf 1 2 3 4 5\nf 4 3 2 1\n").unwrap();
        assert_eq!(
            mesh.buffer.triangles,
            vec![[0, 1, 2], [0, 2, 3], [0, 3, 4], [3, 2, 1], [3, 1, 0]]
        );
    }

    #[test]
    fn all_corner_forms_and_relative_indices() {
        let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvn 0 0 1\n\
                    f 1/1 2/2 3/1\nf 1//1 2//1 3//1\nf 1/1/1 2/2/1 3/1/1\nf -3 -2/1 -1//1\n\
                    v 5 5 5\nf -4 -1 -2\n";
        let mesh = obj(text).unwrap();
        assert_eq!(
            mesh.buffer.triangles,
            vec![[0, 1, 2], [0, 1, 2], [0, 1, 2], [0, 1, 2], [0, 3, 2]]
        );
        assert_eq!(mesh.buffer.vertices[3], [5.0, 5.0, 5.0]);
    }

    #[test]
    fn objects_and_groups_are_merged_and_counted() {
        let text = "mtllib parts.mtl\no first\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\nf 1 2 3\n\
                    o empty\ng second\nv 0 0 1\nf 1 2 4\nf 2 3 4\ng third\ns off\nf 3 1 4\n";
        let mesh = obj(text).unwrap();
        assert_eq!(mesh.objects, 3);
        assert_eq!(mesh.buffer.triangles, vec![[0, 1, 2], [0, 1, 3], [1, 2, 3], [2, 0, 3]]);
    }

    #[test]
    fn forward_references_are_allowed() {
        let mesh = obj("f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n").unwrap();
        assert_eq!(mesh.buffer.triangles, vec![[0, 1, 2]]);
    }

    #[test]
    fn out_of_range_index_is_an_error_naming_the_line() {
        let err = obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 99\n").unwrap_err();
        assert_eq!(err.to_string(), "OBJ line 5: face references vertex 99 but the file defines 3");
        let err = obj("v 0 0 0\nv 1 0 0\nf -3 1 2\n").unwrap_err();
        assert_eq!(
            err.to_string(),
            "OBJ line 3: relative vertex index -3 but only 2 vertices are defined before it"
        );
        let err = obj("v 0 0 0\nf 0 1 1\n").unwrap_err();
        assert_eq!(err.to_string(), "OBJ line 2: vertex index 0 (OBJ indices start at 1)");
        let err = obj("v 0 0 0\nf 1 1 99999999999\n").unwrap_err();
        assert_eq!(err.to_string(), "OBJ line 2: vertex index 99999999999 is too large");
    }

    #[test]
    fn malformed_lines_are_errors() {
        let err = obj("v 0 0 0\nv 1 0 0\nf 1 2\n").unwrap_err();
        assert_eq!(err.to_string(), "OBJ line 3: a face needs at least 3 vertices, this one has 2");
        let err = obj("v 0 0\n").unwrap_err();
        assert_eq!(err.to_string(), "OBJ line 1: a vertex needs 3 coordinates");
        let err = obj("v 0 zero 0\n").unwrap_err();
        assert_eq!(err.to_string(), "OBJ line 1: bad number 'zero'");
        let err = obj("v 0 0 0\nf 1/1/1/1 1 1\n").unwrap_err();
        assert_eq!(err.to_string(), "OBJ line 2: bad face vertex '1/1/1/1'");
        let err = obj("v 0 0 0\nf 1/x 1 1\n").unwrap_err();
        assert_eq!(err.to_string(), "OBJ line 2: bad face vertex '1/x'");
    }

    #[test]
    fn texture_index_overflow_that_panics_tobj_is_ignored() {
        let mesh = obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/-5 2/1 3/1\n").unwrap();
        assert_eq!(mesh.buffer.triangles, vec![[0, 1, 2]]);
    }

    #[test]
    fn crlf_comments_and_continuations() {
        let text = "v 0 0 0 # origin\r\nv 1 \\\r\n 0 0\r\nv 0 1 0\r\nf 1 2 \\\n3\r\n# f 9 9 9\r\n";
        let mesh = obj(text).unwrap();
        assert_eq!(mesh.buffer.vertices[1], [1.0, 0.0, 0.0]);
        assert_eq!(mesh.buffer.triangles, vec![[0, 1, 2]]);
        let err = obj("v 0 0 0\nv 1 \\\n0 0\nf 1 2 7\n").unwrap_err();
        assert_eq!(err.to_string(), "OBJ line 4: face references vertex 7 but the file defines 2");
    }

    #[test]
    fn damaged_files_never_panic() {
        let text = "o a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 -1/1\ng b\nf 1//1 2//1 3//1 \\\n 1\n";
        assert_eq!(obj(text).unwrap().buffer.triangles, vec![[0, 1, 2], [0, 1, 2], [0, 2, 0]]);
        assert!(crate::read_damaged(text.as_bytes(), Format::Obj) > 0);
    }

    #[test]
    fn empty_file_gives_an_empty_buffer() {
        let mesh = obj("# nothing\n").unwrap();
        assert_eq!(mesh.buffer, MeshBuffer::default());
        assert_eq!(mesh.objects, 0);
    }
}
