//! STL, binary and ASCII.
//!
//! A file is binary when its size is exactly `84 + 50 * count` with `count` the 32-bit number
//! at offset 80 (many binary headers start with `solid`, so the header alone decides nothing);
//! otherwise it is ASCII when it starts with `solid`. STL shares no vertices: every triangle
//! brings its own three, and [`dexmorph::Mesh::new`] welds them.

use dexmorph::MeshBuffer;

use crate::{Format, IoError, LoadedMesh};

const HEADER: usize = 80;
const RECORD: usize = 50;

pub(crate) fn read(bytes: &[u8]) -> Result<LoadedMesh, IoError> {
    let declared = binary_count(bytes);
    if let Some(count) = declared {
        if binary_size(count) == Some(bytes.len()) {
            return Ok(loaded(read_binary(bytes, count)?, 1));
        }
    }
    if starts_with_solid(bytes) {
        match read_ascii(bytes) {
            Ok((buffer, solids)) => return Ok(loaded(buffer, solids)),
            Err(err) if looks_like_text(bytes) || declared.is_none() => return Err(err),
            Err(_) => {}
        }
    }
    match declared {
        None => Err(IoError::StlTruncated(format!(
            "{} bytes, but a binary STL needs at least {} and this is no ASCII STL",
            bytes.len(),
            HEADER + 4
        ))),
        Some(count) => Err(IoError::StlTriangleCount {
            declared: count,
            holds: (bytes.len() - HEADER - 4) / RECORD,
            bytes: bytes.len(),
        }),
    }
}

fn loaded(buffer: MeshBuffer, objects: usize) -> LoadedMesh {
    LoadedMesh { buffer, format: Format::Stl, unit: None, objects }
}

/// The triangle count at offset 80, if the file is long enough to have one.
fn binary_count(bytes: &[u8]) -> Option<u32> {
    let field = bytes.get(HEADER..HEADER + 4)?;
    Some(u32::from_le_bytes([field[0], field[1], field[2], field[3]]))
}

fn binary_size(count: u32) -> Option<usize> {
    (count as usize).checked_mul(RECORD)?.checked_add(HEADER + 4)
}

/// Reads `count` records; the caller has checked that the file holds exactly that many.
fn read_binary(bytes: &[u8], count: u32) -> Result<MeshBuffer, IoError> {
    let corners = vertex_count(count as usize)?;
    let mut vertices = Vec::with_capacity(corners as usize);
    for record in bytes[HEADER + 4..].chunks_exact(RECORD) {
        // 12 bytes of normal, 3 vertices of 12 bytes, 2 bytes of attributes.
        for corner in record[12..48].chunks_exact(12) {
            let c = |i: usize| {
                let b = &corner[4 * i..4 * i + 4];
                f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            };
            vertices.push([c(0), c(1), c(2)]);
        }
    }
    Ok(MeshBuffer { vertices, triangles: soup_triangles(corners) })
}

/// The number of vertices of `triangles` unshared triangles, if a mesh can index them.
fn vertex_count(triangles: usize) -> Result<u32, IoError> {
    triangles.checked_mul(3).and_then(|n| u32::try_from(n).ok()).ok_or_else(|| {
        IoError::Stl(format!("{triangles} triangles need more vertices than a mesh can index"))
    })
}

/// Triangles `[0, 1, 2], [3, 4, 5], ...` over `corners` vertices.
fn soup_triangles(corners: u32) -> Vec<[u32; 3]> {
    (0..corners / 3).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect()
}

fn starts_with_solid(bytes: &[u8]) -> bool {
    let text = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let start = text.iter().position(|b| !b.is_ascii_whitespace()).unwrap_or(text.len());
    text[start..].get(..5).is_some_and(|w| w.eq_ignore_ascii_case(b"solid"))
}

/// Whether the bytes after the header could be ASCII text (no control bytes but whitespace).
fn looks_like_text(bytes: &[u8]) -> bool {
    bytes.iter().all(|&b| b.is_ascii_whitespace() || (b' '..=b'~').contains(&b) || b >= 0x80)
}

/// Whitespace-separated words with their 1-based line numbers.
struct Words<'a> {
    bytes: &'a [u8],
    pos: usize,
    line: usize,
}

impl<'a> Words<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        let pos = if bytes.starts_with(b"\xEF\xBB\xBF") { 3 } else { 0 };
        Words { bytes, pos, line: 1 }
    }

    fn skip_whitespace(&mut self) {
        while let Some(&b) = self.bytes.get(self.pos) {
            if !b.is_ascii_whitespace() {
                break;
            }
            if b == b'\n' {
                self.line += 1;
            }
            self.pos += 1;
        }
    }

    /// The next word, or `None` at the end.
    fn next_word(&mut self) -> Option<&'a [u8]> {
        self.skip_whitespace();
        let start = self.pos;
        while self.bytes.get(self.pos).is_some_and(|b| !b.is_ascii_whitespace()) {
            self.pos += 1;
        }
        (self.pos > start).then(|| &self.bytes[start..self.pos])
    }

    /// Skips the rest of the current line (the name after `solid` or `endsolid`).
    fn skip_line(&mut self) {
        while let Some(&b) = self.bytes.get(self.pos) {
            if b == b'\n' {
                break;
            }
            self.pos += 1;
        }
    }

    fn syntax(&self, message: String) -> IoError {
        IoError::StlSyntax { line: self.line, message }
    }

    /// Expects the keyword `keyword` (any case) next.
    fn expect(&mut self, keyword: &str, facets: usize) -> Result<(), IoError> {
        match self.next_word() {
            Some(w) if w.eq_ignore_ascii_case(keyword.as_bytes()) => Ok(()),
            Some(w) => Err(self
                .syntax(format!("expected '{keyword}', found '{}'", String::from_utf8_lossy(w)))),
            None => Err(truncated(&format!("'{keyword}'"), facets)),
        }
    }

    fn number(&mut self, facets: usize) -> Result<f64, IoError> {
        let word = self.next_word().ok_or_else(|| truncated("a number", facets))?;
        std::str::from_utf8(word)
            .ok()
            .and_then(|s| s.parse::<f64>().ok())
            .ok_or_else(|| self.syntax(format!("bad number '{}'", String::from_utf8_lossy(word))))
    }
}

fn truncated(expected: &str, facets: usize) -> IoError {
    IoError::StlTruncated(format!(
        "the file ends where {expected} was expected, after {facets} complete facets"
    ))
}

/// Parses one or more `solid ... endsolid` blocks; returns the buffer and the solid count.
fn read_ascii(bytes: &[u8]) -> Result<(MeshBuffer, usize), IoError> {
    let mut words = Words::new(bytes);
    let mut vertices: Vec<[f64; 3]> = Vec::new();
    let mut solids = 0;
    while let Some(word) = words.next_word() {
        if !word.eq_ignore_ascii_case(b"solid") {
            return Err(words
                .syntax(format!("expected 'solid', found '{}'", String::from_utf8_lossy(word))));
        }
        words.skip_line();
        solids += 1;
        loop {
            let facets = vertices.len() / 3;
            match words.next_word() {
                Some(w) if w.eq_ignore_ascii_case(b"endsolid") => {
                    words.skip_line();
                    break;
                }
                Some(w) if w.eq_ignore_ascii_case(b"facet") => {
                    words.expect("normal", facets)?;
                    for _ in 0..3 {
                        words.number(facets)?;
                    }
                    words.expect("outer", facets)?;
                    words.expect("loop", facets)?;
                    for _ in 0..3 {
                        words.expect("vertex", facets)?;
                        let x = words.number(facets)?;
                        let y = words.number(facets)?;
                        let z = words.number(facets)?;
                        vertices.push([x, y, z]);
                    }
                    words.expect("endloop", facets)?;
                    words.expect("endfacet", facets)?;
                }
                Some(w) => {
                    return Err(words.syntax(format!(
                        "expected 'facet' or 'endsolid', found '{}'",
                        String::from_utf8_lossy(w)
                    )))
                }
                None => return Err(truncated("'endsolid'", facets)),
            }
        }
    }
    let corners = vertex_count(vertices.len() / 3)?;
    Ok((MeshBuffer { vertices, triangles: soup_triangles(corners) }, solids))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn binary(header: &[u8], triangles: &[[[f32; 3]; 3]], declared: u32) -> Vec<u8> {
        let mut out = vec![b' '; HEADER];
        out[..header.len()].copy_from_slice(header);
        out.extend_from_slice(&declared.to_le_bytes());
        for tri in triangles {
            out.extend_from_slice(&[0u8; 12]);
            for v in tri {
                for c in v {
                    out.extend_from_slice(&c.to_le_bytes());
                }
            }
            out.extend_from_slice(&[0u8; 2]);
        }
        out
    }

    const TRI_A: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    const TRI_B: [[f32; 3]; 3] = [[0.5, 0.25, -2.0], [1.5, 0.0, 3.0], [0.0, 1.0, 1e6]];

    #[test]
    fn binary_emits_three_vertices_per_triangle() {
        let bytes = binary(b"binary", &[TRI_A, TRI_B], 2);
        let mesh = read(&bytes).unwrap();
        assert_eq!(mesh.format, Format::Stl);
        assert_eq!(mesh.objects, 1);
        assert_eq!(mesh.buffer.triangles, vec![[0, 1, 2], [3, 4, 5]]);
        assert_eq!(
            mesh.buffer.vertices,
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.5, 0.25, -2.0],
                [1.5, 0.0, 3.0],
                [0.0, 1.0, 1e6],
            ]
        );
    }

    #[test]
    fn binary_whose_header_starts_with_solid_is_binary() {
        let bytes = binary(b"solid exported by some CAD tool", &[TRI_B], 1);
        let mesh = read(&bytes).unwrap();
        assert_eq!(mesh.buffer.vertices[2], [0.0, 1.0, 1e6]);
        assert_eq!(mesh.buffer.triangles.len(), 1);
    }

    #[test]
    fn binary_count_mismatch_names_both_numbers() {
        let mut bytes = binary(b"solid but binary", &[TRI_A, TRI_A, TRI_A], 12);
        assert_eq!(bytes.len(), 234);
        let err = read(&bytes).unwrap_err();
        assert_eq!(
            err.to_string(),
            "binary STL declares 12 triangles but the file holds 3 (234 bytes)"
        );
        bytes.truncate(200);
        assert!(matches!(
            read(&bytes).unwrap_err(),
            IoError::StlTriangleCount { declared: 12, holds: 2, bytes: 200 }
        ));
    }

    #[test]
    fn huge_declared_count_is_an_error_without_allocating() {
        let bytes = binary(b"x", &[TRI_A], u32::MAX);
        let err = read(&bytes).unwrap_err();
        assert_eq!(
            err.to_string(),
            "binary STL declares 4294967295 triangles but the file holds 1 (134 bytes)"
        );
    }

    #[test]
    fn triangle_counts_beyond_32_bit_indices_are_errors() {
        assert_eq!(vertex_count(1_431_655_765).unwrap(), 4_294_967_295);
        assert_eq!(
            vertex_count(1_431_655_766).unwrap_err().to_string(),
            "STL: 1431655766 triangles need more vertices than a mesh can index"
        );
        assert_eq!(soup_triangles(6), vec![[0, 1, 2], [3, 4, 5]]);
    }

    #[test]
    fn binary_shorter_than_its_header_is_truncated() {
        let err = read(&[0u8; 60]).unwrap_err();
        assert!(matches!(err, IoError::StlTruncated(_)), "{err}");
        assert!(err.to_string().starts_with("truncated STL: 60 bytes"), "{err}");
        assert!(matches!(read(b"").unwrap_err(), IoError::StlTruncated(_)));
    }

    #[test]
    fn damaged_files_never_panic() {
        // Only the whole binary file reads; any shorter one disagrees with its count.
        let bytes = binary(b"solid", &[TRI_A, TRI_B], 2);
        assert_eq!(crate::read_damaged(&bytes, Format::Stl), 1);
        // ASCII prefixes that end right after "endsolid" or inside its name still read.
        let ok = crate::read_damaged(ASCII.as_bytes(), Format::Stl);
        assert_eq!(ok, " cube\n".len() + 1);
    }

    #[test]
    fn empty_binary_gives_an_empty_buffer() {
        let mesh = read(&binary(b"", &[], 0)).unwrap();
        assert_eq!(mesh.buffer, MeshBuffer::default());
    }

    const ASCII: &str = "solid cube\n\
        facet normal 0 0 -1\n  outer loop\n    vertex 0 0 0\n    vertex 0 1 0\n    vertex 1 0 0\n  endloop\nendfacet\n\
        facet normal 0 0 1\n  outer loop\n    vertex 1.5e0 -2 3\n    vertex 4 5 6\n    vertex 7 8 9.25\n  endloop\nendfacet\n\
        endsolid cube\n";

    #[test]
    fn ascii_reads_facets_in_order() {
        let mesh = read(ASCII.as_bytes()).unwrap();
        assert_eq!(mesh.objects, 1);
        assert_eq!(mesh.buffer.triangles, vec![[0, 1, 2], [3, 4, 5]]);
        assert_eq!(
            mesh.buffer.vertices,
            vec![
                [0.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.5, -2.0, 3.0],
                [4.0, 5.0, 6.0],
                [7.0, 8.0, 9.25],
            ]
        );
    }

    #[test]
    fn ascii_tolerates_case_crlf_missing_names_and_several_solids() {
        let text = "  SOLID\r\nFacet Normal 0 0 0\r\nOUTER LOOP\r\nVertex 1 2 3\r\nvertex 4 5 6\r\n\tvertex 7 8 9\r\nEndLoop\r\nEndFacet\r\nendsolid\r\n\
             solid second part with spaces facet in name\nfacet normal 1 0 0 outer loop vertex 0 0 1 vertex 0 1 1 vertex 1 1 1 endloop endfacet\nendsolid second";
        let mesh = read(text.as_bytes()).unwrap();
        assert_eq!(mesh.objects, 2);
        assert_eq!(mesh.buffer.triangles.len(), 2);
        assert_eq!(mesh.buffer.vertices[2], [7.0, 8.0, 9.0]);
        assert_eq!(mesh.buffer.vertices[5], [1.0, 1.0, 1.0]);
    }

    #[test]
    fn ascii_with_no_facets_gives_an_empty_buffer() {
        let mesh = read(b"solid x\nendsolid x").unwrap();
        assert_eq!(mesh.buffer, MeshBuffer::default());
        assert_eq!(mesh.objects, 1);
    }

    #[test]
    fn ascii_cut_mid_facet_is_truncated() {
        let cut = &ASCII[..ASCII.find("vertex 4 5 6").unwrap() + 9];
        let err = read(cut.as_bytes()).unwrap_err();
        assert_eq!(
            err.to_string(),
            "truncated STL: the file ends where a number was expected, after 1 complete facets"
        );
        let no_end = &ASCII[..ASCII.find("endsolid").unwrap()];
        let err = read(no_end.as_bytes()).unwrap_err();
        assert_eq!(
            err.to_string(),
            "truncated STL: the file ends where 'endsolid' was expected, after 2 complete facets"
        );
    }

    #[test]
    fn ascii_syntax_errors_name_the_line() {
        let bad = ASCII.replace("vertex 4 5 6", "vertex 4 five 6");
        assert_eq!(
            read(bad.as_bytes()).unwrap_err().to_string(),
            "ASCII STL line 12: bad number 'five'"
        );
        let bad = ASCII.replace("endloop\nendfacet\nfacet", "endloop\nfacet");
        assert_eq!(
            read(bad.as_bytes()).unwrap_err().to_string(),
            "ASCII STL line 8: expected 'endfacet', found 'facet'"
        );
    }

    #[test]
    fn non_finite_values_pass_through_to_the_core() {
        let text = ASCII.replace("vertex 4 5 6", "vertex inf NaN 6");
        let mesh = read(text.as_bytes()).unwrap();
        assert!(mesh.buffer.vertices[4][0].is_infinite());
        assert!(mesh.buffer.vertices[4][1].is_nan());
    }

    #[test]
    fn binary_starting_with_solid_and_wrong_count_reports_the_count() {
        // Header text "solid", binary float data after it, size not matching: the binary
        // reading is the likely one, so the error is about the count, not the ASCII grammar.
        let mut bytes = binary(b"solid part", &[TRI_B, TRI_B], 2);
        bytes.extend_from_slice(&[0u8; 7]);
        let err = read(&bytes).unwrap_err();
        assert_eq!(
            err.to_string(),
            "binary STL declares 2 triangles but the file holds 2 (191 bytes)"
        );
    }
}
