//! Slice stacks on disk: one image per layer and a JSON manifest, in a zip archive or a
//! folder.
//!
//! Layer `k` is the file `layer-0000k.png` (or `.svg`, five digits or more) at the top level,
//! next to `manifest.json`, which says how to place the images (see [`SliceManifest`]). In an
//! archive the manifest comes first; PNG layers are stored as they are (they are compressed
//! already), SVG layers and the manifest are deflated.

use std::io::{Seek, Write};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use serde_json::{json, Value};
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, ZipWriter};

use crate::IoError;

/// The file name of the manifest of a stack.
pub const MANIFEST: &str = "manifest.json";

/// How layers are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LayerFormat {
    /// 8-bit grayscale PNG images.
    Png,
    /// SVG documents of the layers' contours, in millimetres.
    Svg,
}

impl LayerFormat {
    /// The file extension (and the manifest's `format`): `png` or `svg`.
    pub fn extension(self) -> &'static str {
        match self {
            LayerFormat::Png => "png",
            LayerFormat::Svg => "svg",
        }
    }
}

/// The file name of layer `index`: `layer-00012.png`.
pub fn layer_file_name(index: usize, format: LayerFormat) -> String {
    format!("layer-{index:05}.{}", format.extension())
}

/// What a slice stack holds and how its images sit in the model's space.
#[derive(Debug, Clone, PartialEq)]
pub struct SliceManifest {
    /// The layer file format.
    pub format: LayerFormat,
    /// Pixel side, in millimetres.
    pub pixel: f64,
    /// Layer height, in millimetres.
    pub layer_height: f64,
    /// Number of layers.
    pub layers: usize,
    /// Image width and height in pixels.
    pub image_size: [usize; 2],
    /// The rectangle the images cover, `[[xmin, ymin], [xmax, ymax]]`.
    pub image_bounds: [[f64; 2]; 2],
    /// The bounding box of the sliced solid.
    pub bbox: [[f64; 3]; 2],
    /// The bottom of layer 0.
    pub z0: f64,
    /// Rays per pixel side for gray coverage, or `None` for binary layers.
    pub antialias: Option<u32>,
    /// The file the solid came from.
    pub source: String,
    /// The program and version that wrote the stack.
    pub tool: String,
}

impl SliceManifest {
    /// The manifest as the JSON object written to `manifest.json`: the fields above (with
    /// `units` `"mm"`), how pixels are shaded and oriented, and the list of layer files.
    pub fn to_json(&self) -> Value {
        let shading = match self.antialias {
            None => "binary: 255 where at least half of the pixel's layer slab is inside".into(),
            Some(n) => format!(
                "coverage: 255 times the inside fraction of the pixel's layer slab, averaged \
                 over {n} x {n} rays"
            ),
        };
        let files: Vec<String> =
            (0..self.layers).map(|k| layer_file_name(k, self.format)).collect();
        json!({
            "format": self.format.extension(),
            "units": "mm",
            "pixel": self.pixel,
            "layer_height": self.layer_height,
            "layers": self.layers,
            "image_size": self.image_size,
            "image_bounds": self.image_bounds,
            "bbox": self.bbox,
            "z0": self.z0,
            "antialias": self.antialias,
            "shading": shading,
            "orientation": "column 0 starts at xmin, row 0 at ymax; layer k is the slab \
                            z0 + k * layer_height .. z0 + (k + 1) * layer_height",
            "files": files,
            "source": self.source,
            "tool": self.tool,
        })
    }

    fn bytes(&self) -> Vec<u8> {
        let mut text = serde_json::to_string_pretty(&self.to_json()).unwrap_or_default();
        text.push('\n');
        text.into_bytes()
    }
}

/// Where the layers of a stack go, one encoded layer at a time.
pub trait LayerSink {
    /// Stores the encoded image of layer `index`.
    fn add_layer(&mut self, index: usize, bytes: &[u8]) -> Result<(), IoError>;
}

/// A stack written into a zip archive as it is computed.
pub struct SliceArchive<W: Write + Seek> {
    zip: ZipWriter<W>,
    format: LayerFormat,
    modified: DateTime,
}

impl<W: Write + Seek> SliceArchive<W> {
    /// Starts the archive with its manifest; its entries are dated now.
    pub fn new(w: W, manifest: &SliceManifest) -> Result<Self, IoError> {
        Self::dated(w, manifest, SystemTime::now())
    }

    /// Starts the archive with its manifest, its entries dated `time` (in UTC, to the two
    /// seconds of a zip entry; times outside 1980 to 2107 are dated 1980-01-01).
    pub fn dated(w: W, manifest: &SliceManifest, time: SystemTime) -> Result<Self, IoError> {
        let mut archive = SliceArchive {
            zip: ZipWriter::new(w),
            format: manifest.format,
            modified: zip_date(time),
        };
        archive.add(MANIFEST, &manifest.bytes(), CompressionMethod::Deflated)?;
        Ok(archive)
    }

    /// Writes the central directory and returns the writer.
    pub fn finish(self) -> Result<W, IoError> {
        self.zip.finish().map_err(zip_error)
    }

    fn add(&mut self, name: &str, bytes: &[u8], method: CompressionMethod) -> Result<(), IoError> {
        let options = SimpleFileOptions::default()
            .compression_method(method)
            .unix_permissions(0o644)
            .last_modified_time(self.modified);
        self.zip.start_file(name, options).map_err(zip_error)?;
        self.zip.write_all(bytes).map_err(IoError::WriteSlices)
    }
}

impl<W: Write + Seek> LayerSink for SliceArchive<W> {
    fn add_layer(&mut self, index: usize, bytes: &[u8]) -> Result<(), IoError> {
        let method = match self.format {
            LayerFormat::Png => CompressionMethod::Stored,
            LayerFormat::Svg => CompressionMethod::Deflated,
        };
        self.add(&layer_file_name(index, self.format), bytes, method)
    }
}

/// A stack written as files into an existing folder.
pub struct SliceFolder {
    dir: PathBuf,
    format: LayerFormat,
}

impl SliceFolder {
    /// Writes the manifest into the folder `dir`, which must exist.
    pub fn new(dir: &Path, manifest: &SliceManifest) -> Result<Self, IoError> {
        let folder = SliceFolder { dir: dir.to_path_buf(), format: manifest.format };
        folder.write(MANIFEST, &manifest.bytes())?;
        Ok(folder)
    }

    fn write(&self, name: &str, bytes: &[u8]) -> Result<(), IoError> {
        std::fs::write(self.dir.join(name), bytes).map_err(IoError::WriteSlices)
    }
}

impl LayerSink for SliceFolder {
    fn add_layer(&mut self, index: usize, bytes: &[u8]) -> Result<(), IoError> {
        self.write(&layer_file_name(index, self.format), bytes)
    }
}

/// `time` as the date of a zip entry, in UTC (days to a civil date as in Hinnant's
/// `civil_from_days`).
fn zip_date(time: SystemTime) -> DateTime {
    let secs = time.duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let (days, rest) = (secs / 86_400, secs % 86_400);
    let z = days + 719_468;
    let (era, doe) = (z / 146_097, z % 146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + u64::from(month <= 2);
    let (hour, minute, second) = (rest / 3600, rest % 3600 / 60, rest % 60);
    u16::try_from(year)
        .ok()
        .and_then(|year| {
            DateTime::from_date_and_time(
                year,
                month as u8,
                day as u8,
                hour as u8,
                minute as u8,
                second as u8,
            )
            .ok()
        })
        .unwrap_or_default()
}

fn zip_error(e: zip::result::ZipError) -> IoError {
    match e {
        zip::result::ZipError::Io(e) => IoError::WriteSlices(e),
        other => IoError::Slices(other.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use std::io::{Cursor, Read};

    use super::*;

    fn manifest(format: LayerFormat, layers: usize) -> SliceManifest {
        SliceManifest {
            format,
            pixel: 0.05,
            layer_height: 0.1,
            layers,
            image_size: [4, 3],
            image_bounds: [[-0.1, 0.0], [0.1, 0.15]],
            bbox: [[-0.05, 0.05, 1.0], [0.05, 0.1, 1.25]],
            z0: 1.0,
            antialias: None,
            source: "part \"1\".stl".into(),
            tool: "dexmorph test".into(),
        }
    }

    #[test]
    fn an_archive_holds_the_manifest_first_then_the_layers() {
        let m = manifest(LayerFormat::Png, 2);
        let mut archive = SliceArchive::new(Cursor::new(Vec::new()), &m).unwrap();
        archive.add_layer(0, b"first").unwrap();
        archive.add_layer(1, b"second").unwrap();
        let bytes = archive.finish().unwrap().into_inner();
        let mut zip = zip::ZipArchive::new(Cursor::new(bytes)).unwrap();
        let names: Vec<String> =
            (0..zip.len()).map(|i| zip.by_index(i).unwrap().name().unwrap().into_owned()).collect();
        assert_eq!(names, vec!["manifest.json", "layer-00000.png", "layer-00001.png"]);
        let mut text = String::new();
        zip.by_name(MANIFEST).unwrap().read_to_string(&mut text).unwrap();
        let v: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(v["format"], "png");
        assert_eq!(v["units"], "mm");
        assert_eq!(v["layers"], 2);
        assert_eq!(v["image_size"], json!([4, 3]));
        assert_eq!(v["antialias"], Value::Null);
        assert_eq!(v["source"], "part \"1\".stl");
        assert_eq!(v["files"], json!(["layer-00000.png", "layer-00001.png"]));
        let mut layer = Vec::new();
        let mut file = zip.by_name("layer-00001.png").unwrap();
        assert_eq!(file.compression(), CompressionMethod::Stored);
        file.read_to_end(&mut layer).unwrap();
        assert_eq!(layer, b"second");
    }

    #[test]
    fn archive_entries_carry_their_date() {
        let m = manifest(LayerFormat::Png, 1);
        // 2023-11-14 22:13:20 UTC.
        let time = UNIX_EPOCH + std::time::Duration::from_secs(1_700_000_000);
        let mut archive = SliceArchive::dated(Cursor::new(Vec::new()), &m, time).unwrap();
        archive.add_layer(0, b"layer").unwrap();
        let bytes = archive.finish().unwrap().into_inner();
        let mut zip = zip::ZipArchive::new(Cursor::new(bytes)).unwrap();
        for i in 0..zip.len() {
            let d = zip.by_index(i).unwrap().last_modified().unwrap();
            let fields = (d.year(), d.month(), d.day(), d.hour(), d.minute(), d.second());
            assert_eq!(fields, (2023, 11, 14, 22, 13, 20));
        }
        assert_eq!(zip_date(UNIX_EPOCH), DateTime::default());
        let leap = zip_date(UNIX_EPOCH + std::time::Duration::from_secs(951_782_400));
        assert_eq!((leap.year(), leap.month(), leap.day()), (2000, 2, 29));
        let now = SliceArchive::new(Cursor::new(Vec::new()), &m).unwrap();
        assert!(now.modified.year() >= 2025);
    }

    #[test]
    fn a_folder_holds_the_same_files() {
        let dir = tempfile::tempdir().unwrap();
        let m = SliceManifest { antialias: Some(4), ..manifest(LayerFormat::Svg, 1) };
        let mut folder = SliceFolder::new(dir.path(), &m).unwrap();
        folder.add_layer(0, b"<svg/>").unwrap();
        let v: Value =
            serde_json::from_slice(&std::fs::read(dir.path().join(MANIFEST)).unwrap()).unwrap();
        assert_eq!(v["antialias"], 4);
        assert!(v["shading"].as_str().unwrap().contains("4 x 4 rays"));
        assert_eq!(std::fs::read(dir.path().join("layer-00000.svg")).unwrap(), b"<svg/>");
        let missing = SliceFolder::new(&dir.path().join("nope"), &m).err().unwrap();
        assert!(missing.to_string().starts_with("cannot write slices: "), "{missing}");
    }

    #[test]
    fn names_have_five_digits_or_more() {
        assert_eq!(layer_file_name(7, LayerFormat::Svg), "layer-00007.svg");
        assert_eq!(layer_file_name(123456, LayerFormat::Png), "layer-123456.png");
    }
}
