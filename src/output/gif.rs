//! Animated GIFs and PNG stills of a replay (`ipgsim render DIR --gif OUT`): frames drawn
//! by [`raster`](crate::output::raster) in parallel, mapped to one fixed palette
//! ([`palette_colours`]), each frame reduced to the
//! rectangle that changed with unchanged pixels transparent, LZW-compressed by the gif
//! crate in parallel and written in order; the file is written whole or not at all.
//!
//! One palette for the whole animation, not one per frame (the gif crate's NeuQuant,
//! `Frame::from_rgba_speed`): no colour flicker between frames, exact differences between
//! them (small files), and fast: NeuQuant took ~80 ms per 960 x 356 frame on one core
//! (`ipg_hallway`, 131 frames: 5.2 s and 1.6 MB; with this palette 0.3 s and 0.46 MB).

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::fsio::AtomicFile;
use crate::output::raster::{
    FrameRenderer, OptionsError, RasterOptions, encode_png, palette_colours,
};
use crate::output::replay::Replay;

/// Default [`GifOptions::max_frames`]: a minute at 10 frames per second.
pub const DEFAULT_MAX_FRAMES: usize = 600;
/// Palette index of unchanged pixels.
const TRANSPARENT: u8 = 255;
/// The last frame is shown at least this long before the animation loops (centiseconds).
const LAST_FRAME_HOLD_CS: u16 = 150;
/// Frames drawn and compressed in one parallel batch (bounds the memory held).
const BATCH: usize = 24;

/// How an animation is made.
#[derive(Debug, Clone, PartialEq)]
pub struct GifOptions {
    /// How each frame is drawn.
    pub raster: RasterOptions,
    /// Frames per second of the animation (0.1..=50; GIF delays are whole centiseconds).
    /// Default 10.
    pub fps: f64,
    /// Simulated seconds per second of animation, before the `max_frames` cap. The frame
    /// stride is `round(speed / (fps * dt))` steps, at least 1. Default 1.
    pub speed: f64,
    /// Most frames in the animation (at least 2): when the stride would give more, it is
    /// raised until it gives at most this many (the animation plays faster). `None`: no
    /// cap. Default [`DEFAULT_MAX_FRAMES`].
    pub max_frames: Option<usize>,
}

impl Default for GifOptions {
    fn default() -> Self {
        Self {
            raster: RasterOptions::default(),
            fps: 10.0,
            speed: 1.0,
            max_frames: Some(DEFAULT_MAX_FRAMES),
        }
    }
}

impl GifOptions {
    /// Checks every option (the raster options too).
    pub fn validate(&self) -> Result<(), OptionsError> {
        self.raster.validate()?;
        if !(self.fps.is_finite() && (0.1..=50.0).contains(&self.fps)) {
            return Err(OptionsError::new(
                "fps",
                format!(
                    "{} is out of range: 0.1 to 50 frames per second allowed",
                    self.fps
                ),
            ));
        }
        if !(self.speed.is_finite() && self.speed > 0.0 && self.speed <= 1e6) {
            return Err(OptionsError::new(
                "speed",
                format!(
                    "{} is out of range: more than 0 and at most 1e6 allowed",
                    self.speed
                ),
            ));
        }
        if let Some(m) = self.max_frames
            && m < 2
        {
            return Err(OptionsError::new(
                "max_frames",
                format!("{m} is too few: at least 2 (the first and the last frame) allowed"),
            ));
        }
        Ok(())
    }
}

/// What [`write_gif`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct GifSummary {
    /// Frames in the animation.
    pub frames: usize,
    /// Picture width (px).
    pub width: u32,
    /// Picture height (px).
    pub height: u32,
    /// Simulation steps between two frames.
    pub stride: usize,
    /// Simulated seconds per second of animation (`stride * dt * fps`).
    pub playback_speed: f64,
    /// Size of the file (bytes).
    pub bytes: u64,
}

/// Why a picture could not be made.
#[derive(Debug, thiserror::Error)]
pub enum GifError {
    /// An option is out of range.
    #[error("bad render option {0}")]
    Options(#[from] OptionsError),
    /// The replay holds no frame.
    #[error("the replay holds no frame")]
    Empty,
    /// A still of a frame the replay does not have.
    #[error("frame {frame} does not exist: the replay has frames 0 to {last}")]
    NoFrame {
        /// The frame asked for.
        frame: usize,
        /// The replay's last frame.
        last: usize,
    },
    /// The file cannot be written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The encoder refused the picture.
    #[error("{path}: cannot encode: {message}")]
    Encode {
        /// The file.
        path: PathBuf,
        /// The encoder's message.
        message: String,
    },
}

fn io_error(path: &Path) -> impl Fn(std::io::Error) -> GifError + '_ {
    move |source| GifError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn encode_error(path: &Path, e: ::gif::EncodingError) -> GifError {
    match e {
        ::gif::EncodingError::Io(source) => GifError::Io {
            path: path.to_path_buf(),
            source,
        },
        other => GifError::Encode {
            path: path.to_path_buf(),
            message: other.to_string(),
        },
    }
}

/// Number of frames [`frame_indices`] picks from `frames` with `stride`.
pub fn frame_count(frames: usize, stride: usize) -> usize {
    match frames {
        0 => 0,
        n => (n - 1).div_ceil(stride.max(1)) + 1,
    }
}

/// The steps between two frames of the animation of `frames` frames of step `dt`.
pub fn frame_stride(frames: usize, dt: f64, opts: &GifOptions) -> usize {
    let want = opts.speed / (opts.fps * dt);
    let mut stride = if want.is_finite() {
        want.round().clamp(1.0, usize::MAX as f64 / 2.0) as usize
    } else {
        1
    };
    if let Some(m) = opts.max_frames.map(|m| m.max(2))
        && frame_count(frames, stride) > m
    {
        // ceil((n - 1) / s) + 1 <= m  <=>  s >= (n - 1) / (m - 1).
        stride = (frames - 1).div_ceil(m - 1);
    }
    stride
}

/// The frames shown: every `stride`-th from 0, and always the last.
pub fn frame_indices(frames: usize, stride: usize) -> Vec<usize> {
    if frames == 0 {
        return Vec::new();
    }
    let mut v: Vec<usize> = (0..frames).step_by(stride.max(1)).collect();
    if v.last() != Some(&(frames - 1)) {
        v.push(frames - 1);
    }
    v
}

/// Delay of frame `k` (centiseconds) so that `k` frames take `k / fps` seconds on the whole.
fn delay_cs(k: usize, fps: f64) -> u16 {
    let at = |k: usize| (100.0 * k as f64 / fps).round();
    (at(k + 1) - at(k)).clamp(1.0, u16::MAX as f64) as u16
}

/// The animation's palette (`256 * 3` bytes; index [`TRANSPARENT`] unused) and the index
/// of every colour at 5 bits per channel (levels `0, 255/31, ..., 255`: white and black
/// exact).
struct Palette {
    rgb: Vec<u8>,
    table: Vec<u8>,
    /// The 5-bit level nearest each 8-bit value.
    level: [usize; 256],
}

impl Palette {
    fn new() -> Self {
        let colours = palette_colours();
        let table = (0..1usize << 15)
            .map(|q| {
                let at = |shift: usize| (((q >> shift) & 31) * 255 / 31) as i32;
                let (r, g, b) = (at(10), at(5), at(0));
                let d = |c: &[u8; 3]| {
                    let (dr, dg, db) = (c[0] as i32 - r, c[1] as i32 - g, c[2] as i32 - b);
                    2 * dr * dr + 4 * dg * dg + 3 * db * db
                };
                (0..colours.len())
                    .min_by_key(|&k| d(&colours[k]))
                    .unwrap_or(0) as u8
            })
            .collect();
        let mut rgb: Vec<u8> = colours.iter().flatten().copied().collect();
        rgb.resize(256 * 3, 255);
        let level = std::array::from_fn(|v| (v * 31 + 127) / 255);
        Self { rgb, table, level }
    }

    /// The palette index of every pixel of an opaque RGBA picture.
    fn indices(&self, rgba: &[u8]) -> Vec<u8> {
        rgba.chunks_exact(4)
            .map(|p| {
                let l = |c: u8| self.level[c as usize];
                self.table[l(p[0]) << 10 | l(p[1]) << 5 | l(p[2])]
            })
            .collect()
    }
}

/// Frame `cur` as drawn over `prev`: only the rectangle that changed, unchanged pixels
/// transparent (the whole frame when there is no `prev`).
fn changed_frame(prev: Option<&[u8]>, cur: &[u8], w: u16, h: u16) -> ::gif::Frame<'static> {
    let Some(prev) = prev else {
        return ::gif::Frame::from_indexed_pixels(w, h, cur.to_vec(), None);
    };
    let (wu, hu) = (w as usize, h as usize);
    let (mut x0, mut y0, mut x1, mut y1) = (wu, hu, 0, 0);
    for y in 0..hu {
        let (a, b) = (&prev[y * wu..(y + 1) * wu], &cur[y * wu..(y + 1) * wu]);
        if let Some(first) = a.iter().zip(b).position(|(p, q)| p != q) {
            let last = wu
                - 1
                - a.iter()
                    .rev()
                    .zip(b.iter().rev())
                    .position(|(p, q)| p != q)
                    .unwrap_or(0);
            (x0, x1, y0, y1) = (x0.min(first), x1.max(last), y0.min(y), y);
        }
    }
    if x0 > x1 {
        // Nothing changed: one transparent pixel keeps the frame's time.
        return ::gif::Frame::from_indexed_pixels(1, 1, vec![TRANSPARENT], Some(TRANSPARENT));
    }
    let mut buf = Vec::with_capacity((x1 - x0 + 1) * (y1 - y0 + 1));
    for y in y0..=y1 {
        let row = y * wu + x0..y * wu + x1 + 1;
        buf.extend(
            prev[row.clone()]
                .iter()
                .zip(&cur[row])
                .map(|(p, q)| if p == q { TRANSPARENT } else { *q }),
        );
    }
    let (fw, fh) = ((x1 - x0 + 1) as u16, (y1 - y0 + 1) as u16);
    let mut frame = ::gif::Frame::from_indexed_pixels(fw, fh, buf, Some(TRANSPARENT));
    frame.left = x0 as u16;
    frame.top = y0 as u16;
    frame
}

/// Writes the animation of `replay` to `out` (whole or not at all).
pub fn write_gif(replay: &Replay, opts: &GifOptions, out: &Path) -> Result<GifSummary, GifError> {
    opts.validate()?;
    let n = replay.frames();
    if n == 0 {
        return Err(GifError::Empty);
    }
    let stride = frame_stride(n, replay.meta.dt, opts);
    let picks = frame_indices(n, stride);
    let renderer = FrameRenderer::new(replay, &opts.raster);
    let palette = Palette::new();
    let (width, height) = renderer.size();
    let (w16, h16) = (width as u16, height as u16);
    let file = AtomicFile::create(out).map_err(io_error(out))?;
    let mut enc =
        ::gif::Encoder::new(file, w16, h16, &palette.rgb).map_err(|e| encode_error(out, e))?;
    enc.set_repeat(::gif::Repeat::Infinite)
        .map_err(|e| encode_error(out, e))?;
    let mut last: Option<Vec<u8>> = None;
    for (b, batch) in picks.chunks(BATCH).enumerate() {
        let pixels: Vec<Vec<u8>> = batch
            .par_iter()
            .map(|&f| palette.indices(&renderer.draw(f).rgba))
            .collect();
        let frames: Vec<::gif::Frame<'static>> = (0..pixels.len())
            .into_par_iter()
            .map(|k| {
                let prev = match k {
                    0 => last.as_deref(),
                    k => Some(pixels[k - 1].as_slice()),
                };
                let mut frame = changed_frame(prev, &pixels[k], w16, h16);
                frame.make_lzw_pre_encoded();
                frame
            })
            .collect();
        for (k, mut frame) in frames.into_iter().enumerate() {
            let index = b * BATCH + k;
            frame.delay = delay_cs(index, opts.fps);
            if index + 1 == picks.len() {
                frame.delay = frame.delay.max(LAST_FRAME_HOLD_CS);
            }
            enc.write_lzw_pre_encoded_frame(&frame)
                .map_err(|e| encode_error(out, e))?;
        }
        last = pixels.into_iter().last();
    }
    let file = enc.into_inner().map_err(|e| encode_error(out, e))?;
    file.commit().map_err(io_error(out))?;
    let bytes = std::fs::metadata(out).map_err(io_error(out))?.len();
    Ok(GifSummary {
        frames: picks.len(),
        width,
        height,
        stride,
        playback_speed: stride as f64 * replay.meta.dt * opts.fps,
        bytes,
    })
}

/// Writes frame `frame` of `replay` as a PNG picture to `out` (whole or not at all);
/// returns its size (px).
pub fn write_png(
    replay: &Replay,
    frame: usize,
    opts: &RasterOptions,
    out: &Path,
) -> Result<(u32, u32), GifError> {
    opts.validate()?;
    let n = replay.frames();
    if n == 0 {
        return Err(GifError::Empty);
    }
    if frame >= n {
        return Err(GifError::NoFrame { frame, last: n - 1 });
    }
    let img = FrameRenderer::new(replay, opts).draw(frame);
    let bytes = encode_png(&img).map_err(|message| GifError::Encode {
        path: out.to_path_buf(),
        message,
    })?;
    crate::fsio::write_atomic(out, &bytes).map_err(io_error(out))?;
    Ok((img.width, img.height))
}
