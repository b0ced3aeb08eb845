//! Recording frames: numbered PNG files in a directory, or an animated GIF.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use image::codecs::gif::{GifEncoder, Repeat};

use crate::error::ViewerError;

/// Where a recording will go, before it is opened.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RecordTarget {
    /// Numbered PNG files in a directory.
    Directory(PathBuf),
    /// An animated GIF.
    Gif(PathBuf),
}

impl RecordTarget {
    /// Opens the recorder (frames `frame_ms` apart, for a GIF).
    pub fn open(&self, frame_ms: u32) -> Result<Recorder, ViewerError> {
        match self {
            RecordTarget::Directory(d) => Recorder::directory(d),
            RecordTarget::Gif(p) => Recorder::gif(p, frame_ms),
        }
    }
}

/// Where recorded frames go.
pub enum Recorder {
    /// `frame_00000.png`, `frame_00001.png`, … in a directory.
    Directory {
        /// The directory.
        dir: PathBuf,
        /// Frames written so far.
        frames: usize,
    },
    /// One animated GIF, looping forever.
    Gif {
        /// The file.
        path: PathBuf,
        /// Its encoder.
        encoder: Box<GifEncoder<BufWriter<File>>>,
        /// Hundredths of a second between frames.
        delay_cs: u32,
        /// Frames written so far.
        frames: usize,
    },
}

fn write_error(path: &Path, e: impl std::fmt::Display) -> ViewerError {
    ViewerError::Write { path: path.to_path_buf(), reason: e.to_string() }
}

impl Recorder {
    /// Records into `dir` (created if missing).
    pub fn directory(dir: impl Into<PathBuf>) -> Result<Self, ViewerError> {
        let dir = dir.into();
        std::fs::create_dir_all(&dir).map_err(|e| write_error(&dir, e))?;
        Ok(Recorder::Directory { dir, frames: 0 })
    }

    /// Records into an animated GIF at `path`, `frame_ms` apart (GIF's resolution is 10 ms).
    pub fn gif(path: impl Into<PathBuf>, frame_ms: u32) -> Result<Self, ViewerError> {
        let path = path.into();
        let file = File::create(&path).map_err(|e| write_error(&path, e))?;
        // Speed 10 of 1..30: NeuQuant palettes that keep a terrain's gradients, at a few frames a second.
        let mut encoder = GifEncoder::new_with_speed(BufWriter::new(file), 10);
        encoder.set_repeat(Repeat::Infinite).map_err(|e| write_error(&path, e))?;
        Ok(Recorder::Gif { path, encoder: Box::new(encoder), delay_cs: frame_ms.div_ceil(10).max(2), frames: 0 })
    }

    /// Appends a frame.
    pub fn push(&mut self, frame: &image::RgbaImage) -> Result<(), ViewerError> {
        match self {
            Recorder::Directory { dir, frames } => {
                let path = dir.join(format!("frame_{:05}.png", *frames));
                frame.save(&path).map_err(|e| write_error(&path, e))?;
                *frames += 1;
            }
            Recorder::Gif { path, encoder, delay_cs, frames } => {
                let delay = image::Delay::from_numer_denom_ms(*delay_cs * 10, 1);
                encoder
                    .encode_frame(image::Frame::from_parts(frame.clone(), 0, 0, delay))
                    .map_err(|e| write_error(path, e))?;
                *frames += 1;
            }
        }
        Ok(())
    }

    /// Frames recorded so far.
    pub fn frames(&self) -> usize {
        match self {
            Recorder::Directory { frames, .. } | Recorder::Gif { frames, .. } => *frames,
        }
    }

    /// Where the frames go.
    pub fn target(&self) -> &Path {
        match self {
            Recorder::Directory { dir, .. } => dir,
            Recorder::Gif { path, .. } => path,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(v: u8) -> image::RgbaImage {
        image::RgbaImage::from_pixel(8, 6, image::Rgba([v, 255 - v, 40, 255]))
    }

    #[test]
    fn a_directory_gets_numbered_pngs() {
        let dir = std::env::temp_dir().join(format!("viewer-record-{}", std::process::id()));
        let mut r = Recorder::directory(&dir).unwrap();
        r.push(&frame(0)).unwrap();
        r.push(&frame(200)).unwrap();
        assert_eq!(r.frames(), 2);
        let back = image::open(dir.join("frame_00001.png")).unwrap().to_rgba8();
        assert_eq!(back.get_pixel(3, 3).0, [200, 55, 40, 255]);
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn a_gif_holds_every_frame() {
        let path = std::env::temp_dir().join(format!("viewer-record-{}.gif", std::process::id()));
        let mut r = Recorder::gif(&path, 40).unwrap();
        for v in [0, 100, 200] {
            r.push(&frame(v)).unwrap();
        }
        drop(r);
        let decoder = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(File::open(&path).unwrap())).unwrap();
        let frames = image::AnimationDecoder::into_frames(decoder).collect_frames().unwrap();
        assert_eq!(frames.len(), 3);
        assert_eq!(frames[0].delay().numer_denom_ms(), (40, 1));
        std::fs::remove_file(path).unwrap();
    }

    #[test]
    fn an_unwritable_target_is_an_error_naming_it() {
        let e = Recorder::gif("/nonexistent-dir/x.gif", 16).err().unwrap();
        assert!(e.to_string().contains("/nonexistent-dir/x.gif"), "{e}");
    }
}
