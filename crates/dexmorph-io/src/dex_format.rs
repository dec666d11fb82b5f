//! The `.dex` file: a dexel grid with its frame and metadata, compressed and checksummed.
//!
//! `docs/dex-format.md` specifies the layout byte by byte; in short, all little-endian:
//! a 156-byte header (signature, format version, metadata length, the frame's parts as `f64`
//! and `u64`, the depth domain, the fragment count, a CRC-32 of the header and metadata), the
//! metadata as UTF-8 JSON ([`DexMetadata`]), the payload as one zstd frame, and a CRC-32 of
//! the payload's stored bytes. The payload holds the intervals per ray (`u32`) and then the
//! depths, each as the difference of its `f32` bit pattern from a prediction (the same
//! endpoint of the previous ray), both byte-shuffled in blocks of [`SHUFFLE_BLOCK`] values so
//! that the bytes of equal significance sit together. On the dexelized test models the files
//! are 5 to 9 times smaller than the arrays compressed as they are (`docs/dex-format.md`).
//!
//! Writing and reading stream: neither holds more than the grid and one block besides the
//! compressor's window. Reading checks everything once, in order (signature, version, header
//! checksum, frame and sizes, metadata, payload checksum, then the grid's invariants through
//! [`DexelGrid::from_parts`]) and tells a truncated file, a corrupted one, one of another
//! version and one whose arrays are inconsistent apart; it never panics on any input.

use std::io::{self, BufRead, BufReader, Read, Write};
use std::path::Path;

use crc32fast::Hasher;
use dexmorph::{DexelGrid, Frame};

use crate::dex_metadata::DexMetadata;
use crate::error::IoError;

/// The first eight bytes of every `.dex` file: a non-ASCII byte, `DEX`, and the CR LF, EOF and
/// LF bytes that reveal a text-mode transfer (the scheme of PNG's signature).
pub const DEX_MAGIC: [u8; 8] = [0x89, b'D', b'E', b'X', b'\r', b'\n', 0x1a, b'\n'];

/// The format version this build writes and reads.
pub const DEX_VERSION: u32 = 1;

/// Values per byte-shuffled block of the payload.
pub const SHUFFLE_BLOCK: usize = 1 << 16;

/// Bytes of the fixed header, including its checksum.
const HEADER_LEN: usize = 156;

/// The largest metadata block a reader accepts (16 MiB).
const MAX_METADATA: u32 = 1 << 24;

/// The zstd level of the payload: the library's default balance of speed and ratio.
const ZSTD_LEVEL: i32 = 3;

/// A grid and its metadata, as stored in a `.dex` file.
#[derive(Debug, Clone, PartialEq)]
pub struct DexFile {
    /// The grid, bit for bit as written.
    pub grid: DexelGrid,
    /// What the file records about the grid.
    pub metadata: DexMetadata,
}

/// Whether `start` (the first bytes of a file, at least 8 of them) is a `.dex` signature.
pub fn is_dex(start: &[u8]) -> bool {
    start.starts_with(&DEX_MAGIC)
}

/// Writes `grid` and `metadata` as a `.dex` file to `out`.
///
/// Fails with [`IoError::DexMetadata`] before writing anything when the metadata holds a number
/// that is not finite, and with [`IoError::DexWrite`] when `out` fails.
pub fn write_dex<W: Write>(
    out: W,
    grid: &DexelGrid,
    metadata: &DexMetadata,
) -> Result<(), IoError> {
    let meta = metadata.to_json().map_err(IoError::DexMetadata)?.to_string().into_bytes();
    if meta.len() > MAX_METADATA as usize {
        return Err(IoError::DexMetadata(format!("{} bytes exceed the 16 MiB limit", meta.len())));
    }
    let parts = Parts {
        frame: grid.frame(),
        domain: grid.domain(),
        offsets: grid.offsets(),
        depths: grid.depths(),
    };
    write_parts(out, &parts, &meta).map_err(IoError::DexWrite)
}

/// What a file stores of a grid; the writer trusts the arrays to be consistent.
struct Parts<'a> {
    frame: &'a Frame,
    domain: [f32; 2],
    offsets: &'a [u32],
    depths: &'a [f32],
}

fn write_parts<W: Write>(mut out: W, parts: &Parts<'_>, meta: &[u8]) -> io::Result<()> {
    let header = header(parts, meta.len() as u32);
    let mut crc = Hasher::new();
    crc.update(&header);
    crc.update(meta);
    out.write_all(&header)?;
    out.write_all(&crc.finalize().to_le_bytes())?;
    out.write_all(meta)?;

    let mut stored = CrcWriter { inner: &mut out, crc: Hasher::new() };
    let mut encoder = zstd::stream::write::Encoder::new(&mut stored, ZSTD_LEVEL)?;
    encoder.include_checksum(false)?;
    let (offsets, depths) = (parts.offsets, parts.depths);
    let rays = offsets.len() - 1;
    encoder.set_pledged_src_size(Some(4 * (rays + depths.len()) as u64))?;
    let mut block = Vec::with_capacity(4 * SHUFFLE_BLOCK);
    let mut values = Vec::with_capacity(SHUFFLE_BLOCK);
    for start in (0..rays).step_by(SHUFFLE_BLOCK) {
        let end = (start + SHUFFLE_BLOCK).min(rays);
        values.clear();
        values.extend((start..end).map(|r| (offsets[r + 1] - offsets[r]) / 2));
        shuffle(&values, &mut block);
        encoder.write_all(&block)?;
    }
    values.clear();
    let mut previous = 0..0;
    for r in 0..rays {
        let ray = offsets[r] as usize..offsets[r + 1] as usize;
        for index in ray.clone() {
            let predicted = prediction(depths, &previous, index - ray.start, index);
            values.push(depths[index].to_bits().wrapping_sub(predicted));
            if values.len() == SHUFFLE_BLOCK {
                shuffle(&values, &mut block);
                encoder.write_all(&block)?;
                values.clear();
            }
        }
        previous = ray;
    }
    shuffle(&values, &mut block);
    encoder.write_all(&block)?;
    encoder.finish()?;
    let crc = stored.crc.finalize();
    out.write_all(&crc.to_le_bytes())?;
    out.flush()
}

/// The header without its checksum: bytes `0..152`.
fn header(parts: &Parts<'_>, meta_len: u32) -> Vec<u8> {
    let f = parts.frame;
    let mut h = Vec::with_capacity(HEADER_LEN);
    h.extend_from_slice(&DEX_MAGIC);
    h.extend_from_slice(&DEX_VERSION.to_le_bytes());
    h.extend_from_slice(&meta_len.to_le_bytes());
    for v in [f.direction(), f.u(), f.w(), f.origin()] {
        for c in v {
            h.extend_from_slice(&c.to_le_bytes());
        }
    }
    h.extend_from_slice(&f.delta().to_le_bytes());
    h.extend_from_slice(&(f.nu() as u64).to_le_bytes());
    h.extend_from_slice(&(f.nw() as u64).to_le_bytes());
    for d in parts.domain {
        h.extend_from_slice(&d.to_le_bytes());
    }
    h.extend_from_slice(&(parts.depths.len() as u64).to_le_bytes());
    debug_assert_eq!(h.len(), HEADER_LEN - 4);
    h
}

/// The prediction of endpoint `k` of a ray, at `index` in `depths`: the bits of endpoint `k`
/// of the previous ray (at `previous` in `depths`) if it has one, else of the endpoint before it
/// in `depths` (0 for the first). Neighbouring rays cross the same surfaces at nearby depths,
/// so the differences from these predictions are small and repetitive.
fn prediction(depths: &[f32], previous: &std::ops::Range<usize>, k: usize, index: usize) -> u32 {
    if k < previous.len() {
        depths[previous.start + k].to_bits()
    } else if index > 0 {
        depths[index - 1].to_bits()
    } else {
        0
    }
}

/// Byte `k` of value `i` goes to `block[k * n + i]`, for the `n` values.
fn shuffle(values: &[u32], block: &mut Vec<u8>) {
    let n = values.len();
    block.clear();
    block.resize(4 * n, 0);
    let (b0, rest) = block.split_at_mut(n);
    let (b1, rest) = rest.split_at_mut(n);
    let (b2, b3) = rest.split_at_mut(n);
    for ((((v, x0), x1), x2), x3) in values.iter().zip(b0).zip(b1).zip(b2).zip(b3) {
        [*x0, *x1, *x2, *x3] = v.to_le_bytes();
    }
}

/// The inverse of [`shuffle`]: the values of a block of `4 n` bytes.
fn unshuffle(block: &[u8], values: &mut Vec<u32>) {
    let n = block.len() / 4;
    let (b0, rest) = block.split_at(n);
    let (b1, rest) = rest.split_at(n);
    let (b2, b3) = rest.split_at(n);
    values.clear();
    values.extend(
        b0.iter()
            .zip(b1)
            .zip(b2)
            .zip(b3)
            .map(|(((a, b), c), d)| u32::from_le_bytes([*a, *b, *c, *d])),
    );
}

/// Reads the `.dex` file at `path`; see [`read_dex`].
pub fn load_dex(path: &Path) -> Result<DexFile, IoError> {
    let file = std::fs::File::open(path)
        .map_err(|source| IoError::Read { path: path.to_path_buf(), source })?;
    read_dex(file)
}

/// Reads a `.dex` file from `input`, checking everything once (see the module documentation).
///
/// The errors: [`IoError::NotDex`] for another kind of file, [`IoError::DexVersion`] for another
/// format version, [`IoError::DexTruncated`] for a file that ends early,
/// [`IoError::DexCorrupted`] for a checksum that does not match, a payload that does not
/// decompress or bytes after the end, [`IoError::DexInvalid`] for a frame or arrays that break
/// the rules of a grid, [`IoError::DexMetadata`] for metadata off its schema, and
/// [`IoError::DexRead`] when `input` itself fails.
pub fn read_dex<R: Read>(input: R) -> Result<DexFile, IoError> {
    let mut input =
        BufReader::with_capacity(1 << 16, Tracked { inner: input, eof: false, failed: false });
    let mut header = [0u8; HEADER_LEN];
    let truncated_header = |n: usize| {
        IoError::DexTruncated(format!(
            "the file ends inside its {HEADER_LEN}-byte header, after {n} bytes"
        ))
    };
    let n = fill(&mut input, &mut header[..8]).map_err(IoError::DexRead)?;
    if header[..n] != DEX_MAGIC[..n] {
        return Err(IoError::NotDex);
    }
    if n < 8 {
        return Err(truncated_header(n));
    }
    let n = 8 + fill(&mut input, &mut header[8..12]).map_err(IoError::DexRead)?;
    if n < 12 {
        return Err(truncated_header(n));
    }
    let version = le_u32(&header, 8);
    if version != DEX_VERSION {
        return Err(IoError::DexVersion { found: version, supported: DEX_VERSION });
    }
    let n = 12 + fill(&mut input, &mut header[12..]).map_err(IoError::DexRead)?;
    if n < HEADER_LEN {
        return Err(truncated_header(n));
    }
    let meta_len = le_u32(&header, 12);
    if meta_len > MAX_METADATA {
        return Err(IoError::DexCorrupted(format!(
            "the header declares {meta_len} bytes of metadata, more than the 16 MiB limit"
        )));
    }
    let mut meta = Vec::new();
    (&mut input).take(meta_len.into()).read_to_end(&mut meta).map_err(IoError::DexRead)?;
    if meta.len() < meta_len as usize {
        return Err(IoError::DexTruncated(format!(
            "the file ends inside its metadata, after {} of {meta_len} bytes",
            meta.len()
        )));
    }
    let mut crc = Hasher::new();
    crc.update(&header[..HEADER_LEN - 4]);
    crc.update(&meta);
    if crc.finalize() != le_u32(&header, HEADER_LEN - 4) {
        return Err(IoError::DexCorrupted("the header checksum does not match".into()));
    }

    let (frame, domain, fragments) = parse_header(&header)?;
    let metadata = parse_metadata(&meta)?;
    let (offsets, depths) = read_payload(&mut input, frame.rays(), fragments)?;
    let grid = DexelGrid::from_parts(frame, domain, offsets, depths)
        .map_err(|e| IoError::DexInvalid(e.to_string()))?;
    Ok(DexFile { grid, metadata })
}

/// The frame, the depth domain and the fragment count of a header whose checksum matched.
fn parse_header(h: &[u8; HEADER_LEN]) -> Result<(Frame, [f32; 2], usize), IoError> {
    let f64_at = |at: usize| f64::from_le_bytes(h[at..at + 8].try_into().expect("8 bytes"));
    let vec_at = |at: usize| [f64_at(at), f64_at(at + 8), f64_at(at + 16)];
    let size_at = |at: usize, what: &str| {
        let n = u64::from_le_bytes(h[at..at + 8].try_into().expect("8 bytes"));
        usize::try_from(n)
            .map_err(|_| IoError::DexInvalid(format!("{what} {n} does not fit this machine")))
    };
    let (nu, nw) = (size_at(120, "nu")?, size_at(128, "nw")?);
    let frame =
        Frame::from_parts(vec_at(16), vec_at(40), vec_at(64), vec_at(88), f64_at(112), nu, nw)
            .map_err(|e| IoError::DexInvalid(format!("frame: {e}")))?;
    let domain = [f32::from_bits(le_u32(h, 136)), f32::from_bits(le_u32(h, 140))];
    let fragments = size_at(144, "fragment count")?;
    if fragments > u32::MAX as usize || fragments % 2 != 0 {
        return Err(IoError::DexInvalid(format!(
            "the header declares {fragments} fragments (must be even and below 2^32)"
        )));
    }
    Ok((frame, domain, fragments))
}

fn parse_metadata(meta: &[u8]) -> Result<DexMetadata, IoError> {
    let value: serde_json::Value =
        serde_json::from_slice(meta).map_err(|e| IoError::DexMetadata(format!("not JSON: {e}")))?;
    DexMetadata::from_json(&value).map_err(IoError::DexMetadata)
}

/// Decompresses the payload into CSR offsets and depths, then checks its checksum and that the
/// file ends right after it. Inconsistent counts are reported only once the checksum matched.
fn read_payload<R: Read>(
    input: &mut BufReader<Tracked<R>>,
    rays: usize,
    fragments: usize,
) -> Result<(Vec<u32>, Vec<f32>), IoError> {
    let mut stored = CrcBufRead { inner: input, crc: Hasher::new() };
    let mut decoder = zstd::stream::read::Decoder::with_buffer(&mut stored)
        .map_err(IoError::DexRead)?
        .single_frame();
    let mut block = vec![0u8; 4 * SHUFFLE_BLOCK];
    let mut values = Vec::with_capacity(SHUFFLE_BLOCK);
    let mut offsets = Vec::with_capacity(SHUFFLE_BLOCK + 1);
    offsets.push(0u32);
    // The endpoint count so far; past `fragments` the counts are inconsistent, which is
    // reported once the checksum has matched.
    let mut at = 0u64;
    read_blocks(&mut decoder, rays, &mut block, &mut values, |counts| {
        offsets.reserve(counts.len());
        for &c in counts {
            at += 2 * u64::from(c);
            offsets.push(at.min(u64::from(u32::MAX)) as u32);
        }
    })
    .map_err(|e| payload_error(e, &decoder))?;
    // The differences are read as they are, then turned into depths ray by ray in place: each
    // prediction reads only endpoints before it, already restored.
    let mut depths: Vec<f32> = Vec::with_capacity(fragments.min(SHUFFLE_BLOCK));
    read_blocks(&mut decoder, fragments, &mut block, &mut values, |differences| {
        depths.extend(differences.iter().map(|&d| f32::from_bits(d)));
    })
    .map_err(|e| payload_error(e, &decoder))?;
    let consistent = at == fragments as u64;
    let mut probe = [0u8; 1];
    let more = decoder.read(&mut probe).map_err(|e| payload_error(e, &decoder))?;
    if more > 0 {
        return Err(IoError::DexCorrupted(
            "the payload holds more data than the header declares".into(),
        ));
    }
    decoder.finish_frame().map_err(|e| payload_error(e, &decoder))?;
    drop(decoder);
    let computed = stored.crc.finalize();
    let mut trailer = [0u8; 4];
    let n = fill(&mut *stored.inner, &mut trailer).map_err(IoError::DexRead)?;
    if n < 4 {
        return Err(IoError::DexTruncated(format!(
            "the file ends inside its 4-byte payload checksum, after {n} bytes"
        )));
    }
    if u32::from_le_bytes(trailer) != computed {
        return Err(IoError::DexCorrupted("the payload checksum does not match".into()));
    }
    if fill(&mut *stored.inner, &mut probe).map_err(IoError::DexRead)? > 0 {
        return Err(IoError::DexCorrupted("there are bytes after the payload checksum".into()));
    }
    if !consistent {
        return Err(IoError::DexInvalid(format!(
            "the rays hold {at} fragments but the header declares {fragments}"
        )));
    }
    let mut previous = 0..0;
    for r in 0..rays {
        let ray = offsets[r] as usize..offsets[r + 1] as usize;
        for index in ray.clone() {
            let predicted = prediction(&depths, &previous, index - ray.start, index);
            depths[index] = f32::from_bits(depths[index].to_bits().wrapping_add(predicted));
        }
        previous = ray;
    }
    Ok((offsets, depths))
}

type PayloadDecoder<'a, 'b, R> = zstd::stream::read::Decoder<'static, &'a mut CrcBufRead<'b, R>>;

/// Reads `count` values from `decoder` in shuffled blocks, handing each block's values to
/// `per_block`.
fn read_blocks<R: Read>(
    decoder: &mut PayloadDecoder<'_, '_, R>,
    count: usize,
    block: &mut [u8],
    values: &mut Vec<u32>,
    mut per_block: impl FnMut(&[u32]),
) -> io::Result<()> {
    let mut left = count;
    while left > 0 {
        let n = left.min(SHUFFLE_BLOCK);
        let bytes = &mut block[..4 * n];
        decoder.read_exact(bytes)?;
        unshuffle(bytes, values);
        per_block(values);
        left -= n;
    }
    Ok(())
}

/// What a failure inside the payload means, given whether the input ended or failed.
fn payload_error<R: Read>(e: io::Error, decoder: &PayloadDecoder<'_, '_, R>) -> IoError {
    let input = decoder.get_ref().inner.get_ref();
    if input.failed {
        IoError::DexRead(e)
    } else if input.eof {
        IoError::DexTruncated("the file ends inside its compressed payload".into())
    } else {
        IoError::DexCorrupted(format!("the compressed payload does not decode ({e})"))
    }
}

fn le_u32(bytes: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(bytes[at..at + 4].try_into().expect("4 bytes"))
}

/// Reads until `buf` is full or the input ends; returns how many bytes were read.
fn fill(input: &mut impl Read, buf: &mut [u8]) -> io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match input.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

/// A reader that remembers whether its input ended or failed.
struct Tracked<R> {
    inner: R,
    eof: bool,
    failed: bool,
}

impl<R: Read> Read for Tracked<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let r = self.inner.read(buf);
        match &r {
            Ok(0) if !buf.is_empty() => self.eof = true,
            Err(e) if e.kind() != io::ErrorKind::Interrupted => self.failed = true,
            _ => {}
        }
        r
    }
}

/// A buffered reader that hashes exactly the bytes its consumer consumes.
struct CrcBufRead<'a, R> {
    inner: &'a mut BufReader<Tracked<R>>,
    crc: Hasher,
}

impl<R: Read> Read for CrcBufRead<'_, R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let available = self.fill_buf()?;
        let n = available.len().min(buf.len());
        buf[..n].copy_from_slice(&available[..n]);
        self.consume(n);
        Ok(n)
    }
}

impl<R: Read> BufRead for CrcBufRead<'_, R> {
    fn fill_buf(&mut self) -> io::Result<&[u8]> {
        self.inner.fill_buf()
    }

    fn consume(&mut self, amount: usize) {
        let buffered = self.inner.buffer();
        self.crc.update(&buffered[..amount.min(buffered.len())]);
        self.inner.consume(amount);
    }
}

/// A writer that hashes what it writes.
struct CrcWriter<'a, W> {
    inner: &'a mut W,
    crc: Hasher,
}

impl<W: Write> Write for CrcWriter<'_, W> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.crc.update(&buf[..n]);
        Ok(n)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

#[cfg(test)]
mod tests {
    use dexmorph::grid::frame::basis_for;
    use dexmorph::{Axis, DexelizeOptions, Mesh, Progress};
    use proptest::prelude::*;

    use super::*;
    use crate::dex_metadata::DexOperation;

    /// Every bit of two grids: frame parts, domain, offsets and depths.
    fn assert_bits_equal(a: &DexelGrid, b: &DexelGrid) {
        let parts = |g: &DexelGrid| {
            let f = g.frame();
            let mut v: Vec<u64> = [f.direction(), f.u(), f.w(), f.origin()]
                .iter()
                .flatten()
                .chain(&[f.delta()])
                .map(|c| c.to_bits())
                .collect();
            v.extend([f.nu() as u64, f.nw() as u64]);
            v.extend(g.domain().map(|d| u64::from(d.to_bits())));
            v
        };
        assert_eq!(parts(a), parts(b));
        assert_eq!(a.offsets(), b.offsets());
        let bits = |g: &DexelGrid| g.depths().iter().map(|d| d.to_bits()).collect::<Vec<_>>();
        assert!(bits(a) == bits(b), "depths differ");
    }

    fn bytes_of(grid: &DexelGrid, metadata: &DexMetadata) -> Vec<u8> {
        let mut out = Vec::new();
        write_dex(&mut out, grid, metadata).unwrap();
        out
    }

    fn metadata() -> DexMetadata {
        DexMetadata {
            tool: "dexmorph test".into(),
            source: Some("cube.stl".into()),
            units: None,
            scene: None,
            operations: vec![DexOperation {
                op: "segment-dilate".into(),
                radius: 0.25,
                generators: vec![[0.0, 0.0, 0.25]],
            }],
            parameters: serde_json::Map::new(),
        }
    }

    /// A 3 x 2 grid along z with a few intervals.
    fn small_grid() -> DexelGrid {
        let frame = Frame::new(
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.5, -1.0, 2.0],
            0.25,
            3,
            2,
        )
        .unwrap();
        let depths = vec![0.0, 1.5, 0.25, 1.0, 1.25, 3.0, -0.5, 2.0];
        DexelGrid::from_parts(frame, [-1.0, 4.0], vec![0, 2, 2, 6, 6, 6, 8], depths).unwrap()
    }

    fn sphere_grid(direction: [f64; 3], delta: f64) -> DexelGrid {
        let mesh =
            Mesh::new(dexmorph::mesh::primitives::icosphere([0.3, -0.2, 0.1], 1.0, 3)).unwrap();
        let frame = Frame::covering(&mesh.bbox(), direction, delta, delta).unwrap();
        dexmorph::dexelize(&mesh, &frame, &DexelizeOptions::default(), &Progress::new())
            .unwrap()
            .grid
    }

    fn read(bytes: &[u8]) -> Result<DexFile, IoError> {
        read_dex(bytes)
    }

    /// A frame of random geometry: an axis or any direction, any origin and spacing.
    fn frames() -> impl Strategy<Value = Frame> {
        let axes = prop::sample::select(vec![
            [1.0, 0.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
        ]);
        let any = (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64)
            .prop_filter("non-zero", |(x, y, z)| x * x + y * y + z * z > 1e-3)
            .prop_map(|(x, y, z)| [x, y, z]);
        (
            prop_oneof![axes, any],
            prop::array::uniform3(-1e3..1e3f64),
            prop_oneof![Just(0.05), Just(1.0), 1e-4..10.0f64],
            1usize..6,
            1usize..6,
        )
            .prop_map(|(d, origin, delta, nu, nw)| {
                let n = d.iter().map(|c| c * c).sum::<f64>().sqrt();
                let v = d.map(|c| c / n);
                let (u, w) = basis_for(v);
                Frame::new(v, u, w, origin, delta, nu, nw).unwrap()
            })
    }

    /// Random grids: per ray up to 6 intervals of arbitrary f32 depths (with signed zeros,
    /// subnormals and the domain's ends among them), empty rays and single rays included.
    fn grids() -> impl Strategy<Value = DexelGrid> {
        let special = prop::sample::select(vec![-0.0f32, 0.0, 1e-40, -1e-40, -50.0, 50.0]);
        let depth = prop_oneof![special, -50.0..50.0f32];
        (frames(), prop::collection::vec(prop::collection::vec(depth, 0..12), 25)).prop_map(
            |(frame, mut rays)| {
                let mut offsets = vec![0u32];
                let mut depths = Vec::new();
                for r in 0..frame.rays() {
                    let ray = &mut rays[r];
                    ray.sort_by(f32::total_cmp);
                    ray.dedup_by(|a, b| a == b);
                    ray.truncate(ray.len() / 2 * 2);
                    depths.extend_from_slice(ray);
                    offsets.push(depths.len() as u32);
                }
                DexelGrid::from_parts(frame, [-50.0, 50.0], offsets, depths).unwrap()
            },
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]
        #[test]
        fn round_trip_is_bit_exact(grid in grids()) {
            let back = read(&bytes_of(&grid, &metadata())).unwrap();
            assert_bits_equal(&back.grid, &grid);
            prop_assert_eq!(back.metadata, metadata());
        }
    }

    #[test]
    fn grids_across_many_blocks_round_trip() {
        // More rays and fragments than one shuffle block, along an axis and obliquely.
        for (direction, delta) in [(Axis::Z.unit(), 0.005), ([0.3, -0.5, 0.8], 0.004)] {
            let grid = sphere_grid(direction, delta);
            assert!(grid.rays() > 2 * SHUFFLE_BLOCK && grid.fragments() > 2 * SHUFFLE_BLOCK);
            let bytes = bytes_of(&grid, &DexMetadata::default());
            assert_bits_equal(&read(&bytes).unwrap().grid, &grid);
            // The predictions make the file far smaller than the arrays.
            let raw = 4 * (grid.rays() + 1 + grid.fragments());
            assert!(bytes.len() * 4 < raw, "{} bytes for {raw}", bytes.len());
        }
    }

    #[test]
    fn empty_grid_round_trips() {
        let frame = *small_grid().frame();
        let grid = DexelGrid::empty(frame, [0.0, 0.0]);
        assert_bits_equal(&read(&bytes_of(&grid, &DexMetadata::default())).unwrap().grid, &grid);
    }

    #[test]
    fn every_prefix_is_truncated() {
        let bytes = bytes_of(&small_grid(), &metadata());
        for n in 0..bytes.len() {
            match read(&bytes[..n]) {
                Err(IoError::DexTruncated(m)) => assert!(!m.contains('\n')),
                other => panic!("prefix of {n} bytes: {other:?}"),
            }
        }
        assert!(read(&bytes).is_ok());
    }

    #[test]
    fn every_changed_byte_is_an_error() {
        let bytes = bytes_of(&small_grid(), &metadata());
        let mut copy = bytes.clone();
        for i in 0..bytes.len() {
            for flip in [0xff, 0x01] {
                copy[i] = bytes[i] ^ flip;
                let err = read(&copy).expect_err(&format!("byte {i} ^ {flip:#x} went unnoticed"));
                let expected = match i {
                    0..=7 => matches!(err, IoError::NotDex),
                    8..=11 => matches!(err, IoError::DexVersion { .. }),
                    // The metadata length: too long a block runs past the end of the file.
                    12..=15 => matches!(err, IoError::DexCorrupted(_) | IoError::DexTruncated(_)),
                    _ => matches!(err, IoError::DexCorrupted(_)),
                };
                assert!(expected, "byte {i} ^ {flip:#x}: {err}");
                copy[i] = bytes[i];
            }
        }
    }

    #[test]
    fn messages_name_the_problem() {
        let bytes = bytes_of(&small_grid(), &metadata());
        let mut v2 = bytes.clone();
        v2[8..12].copy_from_slice(&2u32.to_le_bytes());
        assert_eq!(
            read(&v2).unwrap_err().to_string(),
            ".dex format version 2 is not supported (this build reads version 1)"
        );
        assert_eq!(
            read(b"solid cube\nendsolid\n").unwrap_err().to_string(),
            "not a .dex file (it does not start with the .dex signature)"
        );
        assert_eq!(
            read(&bytes[..100]).unwrap_err().to_string(),
            "truncated .dex file: the file ends inside its 156-byte header, after 100 bytes"
        );
        let mut header = bytes.clone();
        header[20] ^= 4;
        assert_eq!(
            read(&header).unwrap_err().to_string(),
            "corrupted .dex file: the header checksum does not match"
        );
        let mut payload = bytes.clone();
        let last = payload.len() - 1;
        payload[last] ^= 1;
        assert_eq!(
            read(&payload).unwrap_err().to_string(),
            "corrupted .dex file: the payload checksum does not match"
        );
        let mut longer = bytes.clone();
        longer.push(0);
        assert_eq!(
            read(&longer).unwrap_err().to_string(),
            "corrupted .dex file: there are bytes after the payload checksum"
        );
    }

    /// A file with good checksums around arrays that break a grid's invariants.
    fn written(frame: &Frame, domain: [f32; 2], offsets: &[u32], depths: &[f32]) -> Vec<u8> {
        let mut out = Vec::new();
        let parts = Parts { frame, domain, offsets, depths };
        let meta = DexMetadata::default().to_json().unwrap().to_string();
        write_parts(&mut out, &parts, meta.as_bytes()).unwrap();
        out
    }

    #[test]
    fn inconsistent_arrays_are_invalid() {
        let grid = small_grid();
        let f = grid.frame();
        let two: &[u32] = &[0, 2, 2, 2, 2, 2, 2];
        let cases = [
            (two, vec![1.0, 0.5], [-1.0, 9.0], "ray 0 has depths not strictly increasing"),
            (two, vec![0.0, 20.0], [-1.0, 9.0], "ray 0 has a depth that is not finite or outside"),
            (&[0; 7], vec![], [2.0, 1.0], "depth domain [2.0, 1.0] is not a range"),
        ];
        for (offsets, depths, domain, needle) in cases {
            let err = read(&written(f, domain, offsets, &depths)).unwrap_err();
            assert!(matches!(err, IoError::DexInvalid(_)), "{err}");
            assert!(err.to_string().contains(needle), "{err}");
        }
        // Interval counts that do not add up to the header's fragments, and an odd count.
        for (counts, fragments, needle) in [
            ([1, 0, 2, 0, 0, 0], 8, "the rays hold 6 fragments but the header declares 8"),
            ([1, 0, 2, 1, 0, 0], 6, "the rays hold 8 fragments but the header declares 6"),
            ([0; 6], 3, "the header declares 3 fragments (must be even and below 2^32)"),
        ] {
            let err = read(&by_hand(f, &counts, &vec![0; fragments])).unwrap_err();
            assert!(matches!(err, IoError::DexInvalid(_)), "{err}");
            assert!(err.to_string().contains(needle), "{err}");
        }
    }

    /// A file built from the layout of `docs/dex-format.md` alone, with the given interval
    /// counts and depth differences, checksums right.
    fn by_hand(frame: &Frame, counts: &[u32], differences: &[u32]) -> Vec<u8> {
        let fragments = differences.len();
        let mut file = DEX_MAGIC.to_vec();
        file.extend_from_slice(&1u32.to_le_bytes());
        file.extend_from_slice(&2u32.to_le_bytes());
        for v in [frame.direction(), frame.u(), frame.w(), frame.origin()] {
            v.iter().for_each(|c| file.extend_from_slice(&c.to_le_bytes()));
        }
        file.extend_from_slice(&frame.delta().to_le_bytes());
        file.extend_from_slice(&(frame.nu() as u64).to_le_bytes());
        file.extend_from_slice(&(frame.nw() as u64).to_le_bytes());
        file.extend_from_slice(&0f32.to_le_bytes());
        file.extend_from_slice(&10f32.to_le_bytes());
        file.extend_from_slice(&(fragments as u64).to_le_bytes());
        let crc = crc32fast::hash(&[&file[..], b"{}"].concat());
        file.extend_from_slice(&crc.to_le_bytes());
        file.extend_from_slice(b"{}");
        let mut payload = Vec::new();
        shuffle(counts, &mut payload);
        let mut shuffled = Vec::new();
        shuffle(differences, &mut shuffled);
        payload.extend_from_slice(&shuffled);
        let stored = zstd::encode_all(&payload[..], 3).unwrap();
        file.extend_from_slice(&stored);
        file.extend_from_slice(&crc32fast::hash(&stored).to_le_bytes());
        file
    }

    #[test]
    fn a_file_made_by_hand_reads() {
        let f = *small_grid().frame();
        let b = f32::to_bits;
        // Ray 0 holds [1, 2]: predicted 0 (nothing before), then the endpoint before it.
        // Ray 1 holds [1.5, 2.5]: each endpoint predicted by the same endpoint of ray 0.
        // Ray 2 holds [3, 4, 5, 6]: two from ray 1, then the endpoint before each.
        let differences = [
            b(1.0),
            b(2.0) - b(1.0),
            b(1.5) - b(1.0),
            b(2.5) - b(2.0),
            b(3.0) - b(1.5),
            b(4.0) - b(2.5),
            b(5.0) - b(4.0),
            b(6.0) - b(5.0),
        ];
        let grid = read(&by_hand(&f, &[1, 1, 2, 0, 0, 0], &differences)).unwrap().grid;
        assert_eq!(grid.offsets(), &[0, 2, 4, 8, 8, 8, 8]);
        assert_eq!(grid.depths(), &[1.0, 2.0, 1.5, 2.5, 3.0, 4.0, 5.0, 6.0]);
        assert_eq!(grid.domain(), [0.0, 10.0]);
        assert_bits_equal(&read(&bytes_of(&grid, &DexMetadata::default())).unwrap().grid, &grid);
    }

    #[test]
    fn a_bad_frame_is_invalid() {
        let mut bytes = bytes_of(&small_grid(), &DexMetadata::default());
        // u = (1, 0, 0) becomes (2, 0, 0); the header checksum is made to match again.
        bytes[40..48].copy_from_slice(&2.0f64.to_le_bytes());
        let meta_len = le_u32(&bytes, 12) as usize;
        let mut crc = Hasher::new();
        crc.update(&bytes[..152]);
        crc.update(&bytes[156..156 + meta_len]);
        bytes[152..156].copy_from_slice(&crc.finalize().to_le_bytes());
        let err = read(&bytes).unwrap_err().to_string();
        assert!(
            err.starts_with("invalid .dex file: frame: invalid parameter: frame basis"),
            "{err}"
        );
    }

    #[test]
    fn metadata_off_its_schema_is_refused() {
        let f = *small_grid().frame();
        let mut out = Vec::new();
        let parts = Parts { frame: &f, domain: [0.0, 1.0], offsets: &[0; 7], depths: &[] };
        write_parts(&mut out, &parts, br#"{"author": "me"}"#).unwrap();
        let err = read(&out).unwrap_err().to_string();
        assert!(err.starts_with("invalid .dex metadata: unknown metadata key 'author'"), "{err}");
        let mut bad = metadata();
        bad.operations[0].radius = f64::INFINITY;
        let err = write_dex(Vec::new(), &small_grid(), &bad).unwrap_err().to_string();
        assert!(err.starts_with("invalid .dex metadata: operation 0"), "{err}");
    }

    /// Yields `limit` bytes of `data`, then fails.
    struct Failing<'a> {
        data: &'a [u8],
        limit: usize,
    }

    impl Read for Failing<'_> {
        fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
            if self.limit == 0 {
                return Err(io::Error::other("disk on fire"));
            }
            let n = buf.len().min(self.limit).min(self.data.len());
            buf[..n].copy_from_slice(&self.data[..n]);
            self.data = &self.data[n..];
            self.limit -= n;
            Ok(n)
        }
    }

    impl Write for Failing<'_> {
        fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
            if self.limit == 0 {
                return Err(io::Error::other("disk full"));
            }
            let n = buf.len().min(self.limit);
            self.limit -= n;
            Ok(n)
        }

        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn failing_input_and_output_are_reported() {
        let grid = sphere_grid(Axis::Z.unit(), 0.05);
        let bytes = bytes_of(&grid, &metadata());
        for limit in [4, 200, bytes.len() / 2, bytes.len() - 2] {
            let err = read_dex(Failing { data: &bytes, limit }).unwrap_err();
            assert_eq!(err.to_string(), "cannot read .dex data: disk on fire", "at {limit}");
        }
        for limit in [0, 100, bytes.len() / 2] {
            let err = write_dex(Failing { data: &[], limit }, &grid, &metadata()).unwrap_err();
            assert_eq!(err.to_string(), "cannot write .dex: disk full", "at {limit}");
        }
    }

    #[test]
    fn load_names_a_missing_file() {
        let err = load_dex(Path::new("/nonexistent/grid.dex")).unwrap_err().to_string();
        assert!(err.starts_with("cannot read /nonexistent/grid.dex: "), "{err}");
        assert!(is_dex(&bytes_of(&small_grid(), &metadata())));
        assert!(!is_dex(b"\x89DEX"));
    }
}
