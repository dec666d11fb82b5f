//! 8-bit PNG images: grayscale (depth maps) and RGBA (renders).

use std::io::Write;

use png::{BitDepth, ColorType, EncodingError, PixelDimensions, Unit};

use crate::IoError;

/// Writes a `width` x `height` 8-bit grayscale PNG; `pixels` holds one byte per pixel, row
/// by row from the top.
pub fn write_png_gray8(
    w: impl Write,
    width: u32,
    height: u32,
    pixels: &[u8],
) -> Result<(), IoError> {
    write(w, width, height, pixels, ColorType::Grayscale, "gray", None)
}

/// Writes a `width` x `height` 8-bit grayscale PNG like [`write_png_gray8`], whose pixels
/// are squares of side `pixel_mm` millimetres: the image says so in its `pHYs` chunk, in
/// pixels per metre (rounded; `pixel_mm` must be positive and finite).
pub fn write_png_gray8_sized(
    w: impl Write,
    width: u32,
    height: u32,
    pixels: &[u8],
    pixel_mm: f64,
) -> Result<(), IoError> {
    if !(pixel_mm > 0.0 && pixel_mm.is_finite()) {
        return Err(IoError::Png(format!("pixel size {pixel_mm} mm must be positive and finite")));
    }
    // The cast saturates: pixels under a micrometre get the largest count a PNG holds.
    let per_metre = (1000.0 / pixel_mm).round().max(1.0) as u32;
    let dims = PixelDimensions { xppu: per_metre, yppu: per_metre, unit: Unit::Meter };
    write(w, width, height, pixels, ColorType::Grayscale, "gray", Some(dims))
}

/// Writes a `width` x `height` 8-bit RGBA PNG; `pixels` holds four bytes per pixel (red,
/// green, blue, alpha), row by row from the top.
pub fn write_png_rgba8(
    w: impl Write,
    width: u32,
    height: u32,
    pixels: &[u8],
) -> Result<(), IoError> {
    write(w, width, height, pixels, ColorType::Rgba, "RGBA", None)
}

fn write(
    w: impl Write,
    width: u32,
    height: u32,
    pixels: &[u8],
    color: ColorType,
    name: &str,
    dims: Option<PixelDimensions>,
) -> Result<(), IoError> {
    if width == 0 || height == 0 {
        return Err(IoError::Png(format!(
            "image dimensions must be positive, got {width}x{height}"
        )));
    }
    let channels = color.samples() as u64;
    let needed = u64::from(width) * u64::from(height) * channels;
    if pixels.len() as u64 != needed {
        return Err(IoError::Png(format!(
            "a {width}x{height} {name} image needs {needed} bytes, got {}",
            pixels.len()
        )));
    }
    let mut encoder = png::Encoder::new(w, width, height);
    encoder.set_color(color);
    encoder.set_depth(BitDepth::Eight);
    encoder.set_pixel_dims(dims);
    let mut writer = encoder.write_header().map_err(encoding)?;
    writer.write_image_data(pixels).map_err(encoding)?;
    writer.finish().map_err(encoding)
}

fn encoding(e: EncodingError) -> IoError {
    match e {
        EncodingError::IoError(e) => IoError::Write(e),
        other => IoError::Png(other.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decode(bytes: &[u8]) -> (png::OutputInfo, Vec<u8>) {
        let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
        let mut reader = decoder.read_info().unwrap();
        let mut out = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut out).unwrap();
        out.truncate(info.buffer_size());
        (info, out)
    }

    #[test]
    fn gray_round_trips() {
        let pixels: Vec<u8> = (0..12).map(|i| i * 20).collect();
        let mut bytes = Vec::new();
        write_png_gray8(&mut bytes, 4, 3, &pixels).unwrap();
        assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"));
        let (info, out) = decode(&bytes);
        assert_eq!((info.width, info.height), (4, 3));
        assert_eq!(info.color_type, ColorType::Grayscale);
        assert_eq!(info.bit_depth, BitDepth::Eight);
        assert_eq!(out, pixels);
    }

    #[test]
    fn sized_gray_images_carry_their_pixels_per_metre() {
        let mut bytes = Vec::new();
        write_png_gray8_sized(&mut bytes, 2, 1, &[0, 255], 0.05).unwrap();
        let reader = png::Decoder::new(std::io::Cursor::new(&bytes)).read_info().unwrap();
        let dims = reader.info().pixel_dims.unwrap();
        assert_eq!((dims.xppu, dims.yppu, dims.unit), (20_000, 20_000, Unit::Meter));
        let (_, out) = decode(&bytes);
        assert_eq!(out, [0, 255]);
        let mut plain = Vec::new();
        write_png_gray8(&mut plain, 2, 1, &[0, 255]).unwrap();
        let reader = png::Decoder::new(std::io::Cursor::new(&plain)).read_info().unwrap();
        assert!(reader.info().pixel_dims.is_none());
        let err = write_png_gray8_sized(Vec::new(), 1, 1, &[0], 0.0).unwrap_err();
        assert_eq!(err.to_string(), "PNG: pixel size 0 mm must be positive and finite");
    }

    #[test]
    fn rgba_round_trips() {
        let pixels: Vec<u8> = (0..2 * 2 * 4).map(|i| 255 - i * 7).collect();
        let mut bytes = Vec::new();
        write_png_rgba8(&mut bytes, 2, 2, &pixels).unwrap();
        let (info, out) = decode(&bytes);
        assert_eq!((info.width, info.height), (2, 2));
        assert_eq!(info.color_type, ColorType::Rgba);
        assert_eq!(out, pixels);
    }

    #[test]
    fn wrong_pixel_count_and_zero_size_are_errors() {
        let err = write_png_gray8(Vec::new(), 10, 10, &[0; 99]).unwrap_err();
        assert_eq!(err.to_string(), "PNG: a 10x10 gray image needs 100 bytes, got 99");
        let err = write_png_rgba8(Vec::new(), 2, 1, &[0; 2]).unwrap_err();
        assert_eq!(err.to_string(), "PNG: a 2x1 RGBA image needs 8 bytes, got 2");
        let err = write_png_gray8(Vec::new(), 0, 5, &[]).unwrap_err();
        assert_eq!(err.to_string(), "PNG: image dimensions must be positive, got 0x5");
    }

    struct Failing;

    impl Write for Failing {
        fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
            Err(std::io::Error::other("disk full"))
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn writer_failure_is_reported() {
        let err = write_png_gray8(Failing, 1, 1, &[7]).unwrap_err();
        assert!(matches!(err, IoError::Write(_)), "{err:?}");
        assert_eq!(err.to_string(), "cannot write PNG: disk full");
    }
}
