use std::fs;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::error::{RenderError, Result};

/// An 8-bit sRGB RGBA image, rows top to bottom, 4 bytes a pixel, no padding.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height * 4` bytes, row-major from the top-left pixel.
    pub rgba: Vec<u8>,
}

impl Image {
    /// A `width`×`height` image filled with one sRGB RGBA value.
    pub fn filled(width: u32, height: u32, rgba: [u8; 4]) -> Self {
        let n = width as usize * height as usize;
        let mut data = Vec::with_capacity(n * 4);
        for _ in 0..n {
            data.extend_from_slice(&rgba);
        }
        Self {
            width,
            height,
            rgba: data,
        }
    }

    /// The pixel at column `x`, row `y` (0,0 = top left), or `None` outside the image.
    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 4]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = (y as usize * self.width as usize + x as usize) * 4;
        let p = self.rgba.get(i..i + 4)?;
        Some([p[0], p[1], p[2], p[3]])
    }

    /// Encodes the image as PNG (fast compression, suited to many frames) into memory.
    pub fn encode_png(&self) -> Result<Vec<u8>> {
        let mut out = Vec::with_capacity(self.rgba.len() / 4);
        self.encode_png_to(&mut out, PngSpeed::Still)?;
        Ok(out)
    }

    fn encode_png_to<W: Write>(&self, w: W, speed: PngSpeed) -> Result<()> {
        encode_png(w, self.width, self.height, &self.rgba, speed)
    }

    /// Encodes the image as PNG the way [`crate::FrameWriter`] writes frames (fastest
    /// settings) into memory.
    pub fn encode_png_frame(&self) -> Result<Vec<u8>> {
        let mut out = Vec::with_capacity(self.rgba.len() / 4);
        self.encode_png_to(&mut out, PngSpeed::Frames)?;
        Ok(out)
    }

    /// Writes the image as a PNG file.
    ///
    /// The data goes to a temporary file in the same directory first, which is renamed to
    /// `path` once complete, so a reader never sees a half-written PNG.
    pub fn write_png(&self, path: impl AsRef<Path>) -> Result<()> {
        self.write_png_with(path.as_ref(), PngSpeed::Still)
    }

    /// [`Image::write_png`] with the given encoder settings.
    pub(crate) fn write_png_with(&self, path: &Path, speed: PngSpeed) -> Result<()> {
        write_atomically(path, |w| self.encode_png_to(w, speed))
    }
}

/// PNG encoder settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum PngSpeed {
    /// Adaptive row filters, fast deflate: small files (pictures, charts).
    Still,
    /// `Up` row filter, fastest deflate: 2-3× faster, 1.4-2.5× larger files (frames).
    Frames,
}

fn encode_png<W: Write>(w: W, width: u32, height: u32, data: &[u8], speed: PngSpeed) -> Result<()> {
    let mut enc = png::Encoder::new(w, width, height);
    enc.set_color(png::ColorType::Rgba);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(match speed {
        PngSpeed::Still => png::Compression::Fast,
        PngSpeed::Frames => png::Compression::Fastest,
    });
    enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
    let mut writer = enc
        .write_header()
        .map_err(|e| RenderError::Png(e.to_string()))?;
    writer
        .write_image_data(data)
        .map_err(|e| RenderError::Png(e.to_string()))?;
    writer.finish().map_err(|e| RenderError::Png(e.to_string()))
}

/// Writes through `write` into `path.tmp-<pid>` next to `path`, then renames it onto `path`.
pub(crate) fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<fs::File>) -> Result<()>,
) -> Result<()> {
    let io = |source| RenderError::Io {
        path: path.to_path_buf(),
        source,
    };
    let name = path
        .file_name()
        .ok_or_else(|| io(std::io::Error::other("path has no file name")))?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".tmp-{}", std::process::id()));
    let tmp: PathBuf = path.with_file_name(tmp_name);
    let result = (|| {
        let file = fs::File::create(&tmp).map_err(io)?;
        let mut w = BufWriter::with_capacity(1 << 20, file);
        write(&mut w)?;
        w.flush().map_err(io)?;
        fs::rename(&tmp, path).map_err(io)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn png_round_trip_and_no_temp_left() {
        let dir = std::env::temp_dir().join(format!("flatbed-render-img-{}", std::process::id()));
        fs::create_dir_all(&dir).expect("temp dir");
        let mut img = Image::filled(7, 5, [10, 20, 30, 255]);
        img.rgba[0] = 200;
        let path = dir.join("a.png");
        img.write_png(&path).expect("write");
        let dec = png::Decoder::new(std::io::BufReader::new(
            fs::File::open(&path).expect("open"),
        ));
        let mut reader = dec.read_info().expect("info");
        let mut buf = vec![0; reader.output_buffer_size().expect("size")];
        let info = reader.next_frame(&mut buf).expect("frame");
        assert_eq!((info.width, info.height), (7, 5));
        assert_eq!(&buf[..4], &[200, 20, 30, 255]);
        let names: Vec<_> = fs::read_dir(&dir)
            .expect("dir")
            .map(|e| e.expect("entry").file_name())
            .collect();
        assert_eq!(names.len(), 1, "only the PNG should remain: {names:?}");
        let _ = fs::remove_dir_all(&dir);
    }
}
