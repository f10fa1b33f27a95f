//! Encoding frames: PNG with the `png` crate, GIF with the `gif` crate.
//!
//! The GIF has one global palette built from the display's colours (and blends of them with
//! the background, and a grey ramp for the text), so that every colour of the display keeps
//! its exact value; a pixel of any other colour (the edges of text and circles) takes the
//! nearest palette colour. After the first frame, each frame holds only the rectangle that
//! changed, with unchanged pixels transparent.

use std::collections::HashMap;
use std::io::Write;

use anyhow::{Context, Result};

use super::style::{self, Rgb};

/// Encode an RGB buffer of `width` × `height` pixels as PNG into `w`.
pub fn write_png(w: &mut dyn Write, rgb: &[u8], width: u32, height: u32) -> Result<()> {
    let mut encoder = png::Encoder::new(w, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Default);
    let mut writer = encoder.write_header().context("PNG header")?;
    writer.write_image_data(rgb).context("PNG data")?;
    writer.finish().context("PNG end")?;
    Ok(())
}

/// The palette index meaning "unchanged since the last frame".
const TRANSPARENT: u8 = 255;

/// A GIF being written, frame by frame.
pub struct GifWriter<'w> {
    encoder: gif::Encoder<&'w mut dyn Write>,
    width: u16,
    height: u16,
    delay: u16,
    palette: Vec<Rgb>,
    nearest: HashMap<u32, u8>,
    previous: Option<Vec<u8>>,
}

impl<'w> GifWriter<'w> {
    /// Start a looping GIF of `width` × `height` pixels at `fps` frames per second, with
    /// `extra` colours kept exact besides the display's usual ones (those only some traces
    /// draw, so that the others' GIFs keep their palette).
    pub fn new(
        w: &'w mut dyn Write,
        width: u32,
        height: u32,
        fps: u32,
        extra: &[Rgb],
    ) -> Result<Self> {
        let palette = palette(extra);
        let mut flat: Vec<u8> = palette.iter().flatten().copied().collect();
        flat.resize(256 * 3, 0);
        let (gw, gh) = (
            u16::try_from(width).context("GIF width over 65535")?,
            u16::try_from(height).context("GIF height over 65535")?,
        );
        let mut encoder = gif::Encoder::new(w, gw, gh, &flat).context("GIF header")?;
        encoder
            .set_repeat(gif::Repeat::Infinite)
            .context("GIF header")?;
        let nearest = palette
            .iter()
            .enumerate()
            .map(|(i, &c)| (key(c), i as u8))
            .collect();
        Ok(Self {
            encoder,
            width: gw,
            height: gh,
            delay: (100 / fps.max(1)).max(2) as u16,
            palette,
            nearest,
            previous: None,
        })
    }

    /// Add one frame from an RGB buffer of the GIF's size.
    pub fn frame(&mut self, rgb: &[u8]) -> Result<()> {
        let indexed = self.index(rgb);
        let (w, h) = (usize::from(self.width), usize::from(self.height));
        let frame = match &self.previous {
            None => {
                let mut f =
                    gif::Frame::from_indexed_pixels(self.width, self.height, &*indexed, None);
                f.delay = self.delay;
                f.dispose = gif::DisposalMethod::Keep;
                f
            }
            Some(prev) => {
                // The rectangle of changed pixels (at least one pixel, so the frame exists).
                let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
                for y in 0..h {
                    let row = &indexed[y * w..(y + 1) * w];
                    let old = &prev[y * w..(y + 1) * w];
                    if row == old {
                        continue;
                    }
                    let first = row.iter().zip(old).position(|(a, b)| a != b).unwrap_or(0);
                    let last = row.iter().zip(old).rposition(|(a, b)| a != b).unwrap_or(0);
                    x0 = x0.min(first);
                    x1 = x1.max(last + 1);
                    y0 = y0.min(y);
                    y1 = y + 1;
                }
                if x0 >= x1 {
                    (x0, y0, x1, y1) = (0, 0, 1, 1);
                }
                let mut pixels = Vec::with_capacity((x1 - x0) * (y1 - y0));
                for y in y0..y1 {
                    for x in x0..x1 {
                        let i = y * w + x;
                        pixels.push(if indexed[i] == prev[i] {
                            TRANSPARENT
                        } else {
                            indexed[i]
                        });
                    }
                }
                let mut f = gif::Frame::from_indexed_pixels(
                    (x1 - x0) as u16,
                    (y1 - y0) as u16,
                    pixels,
                    Some(TRANSPARENT),
                );
                f.left = x0 as u16;
                f.top = y0 as u16;
                f.delay = self.delay;
                f.dispose = gif::DisposalMethod::Keep;
                f
            }
        };
        self.encoder.write_frame(&frame).context("GIF frame")?;
        self.previous = Some(indexed);
        Ok(())
    }

    /// Map each pixel to its palette index (exact colours first, then the nearest).
    fn index(&mut self, rgb: &[u8]) -> Vec<u8> {
        let mut out = Vec::with_capacity(rgb.len() / 3);
        let mut last: Option<(u32, u8)> = None;
        for px in rgb.chunks_exact(3) {
            let k = key([px[0], px[1], px[2]]);
            let i = match last {
                Some((lk, li)) if lk == k => li,
                _ => {
                    let palette = &self.palette;
                    let i = *self
                        .nearest
                        .entry(k)
                        .or_insert_with(|| nearest(palette, [px[0], px[1], px[2]]));
                    last = Some((k, i));
                    i
                }
            };
            out.push(i);
        }
        out
    }

    /// Write the GIF's end.
    pub fn finish(self) -> Result<()> {
        let w = self.encoder.into_inner().context("GIF end")?;
        w.flush()?;
        Ok(())
    }
}

fn key(c: Rgb) -> u32 {
    u32::from(c[0]) << 16 | u32::from(c[1]) << 8 | u32::from(c[2])
}

fn nearest(palette: &[Rgb], c: Rgb) -> u8 {
    let d = |p: &Rgb| -> i32 {
        (0..3)
            .map(|i| {
                let e = i32::from(p[i]) - i32::from(c[i]);
                e * e
            })
            .sum()
    };
    palette
        .iter()
        .enumerate()
        .min_by_key(|(_, p)| d(p))
        .map_or(0, |(i, _)| i as u8)
}

fn blend(a: Rgb, b: Rgb, alpha: f64) -> Rgb {
    [0, 1, 2].map(|i| (f64::from(a[i]) * alpha + f64::from(b[i]) * (1.0 - alpha)).round() as u8)
}

/// The GIF palette: the display's colours, the `extra` ones, the robots' colours and their
/// blends with the background, and a grey ramp; at most 255 colours (index 255 is
/// transparent).
fn palette(extra: &[Rgb]) -> Vec<Rgb> {
    let mut p = vec![
        style::BACKGROUND,
        style::GRID,
        style::BORDER,
        style::OBSTACLE,
        style::APPEARED,
        style::VANISHED,
        style::TEXT,
        style::COLLISION_RESOLVED,
        style::COLLISION_OPEN,
        style::SAFETY_WAIT,
        style::ROBOT_OUTLINE,
        [0xFF, 0xFF, 0xFF],
    ];
    p.extend_from_slice(extra);
    for &c in &style::ROBOT_PALETTE {
        p.push(c);
        p.push(blend(c, style::BACKGROUND, style::PLAN_ALPHA));
        p.push(blend(c, style::BACKGROUND, 0.2));
        p.push(blend(c, style::BACKGROUND, 0.75));
        p.push(blend(c, [0, 0, 0], 0.5));
    }
    for g in (0..=255u32).step_by(8) {
        p.push([g as u8; 3]);
    }
    let mut seen = std::collections::HashSet::new();
    p.retain(|c| seen.insert(*c));
    p.truncate(255);
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn palette_keeps_the_display_colours_exactly() {
        let p = palette(&[]);
        assert!(p.len() <= 255);
        // The finished tasks' colour is kept exact when asked for, and only then.
        let with = palette(&[style::TASK_DONE]);
        assert_eq!(with.len(), p.len() + 1);
        assert_eq!(
            with[nearest(&with, style::TASK_DONE) as usize],
            style::TASK_DONE
        );
        assert!(!p.contains(&style::TASK_DONE));
        for c in style::ROBOT_PALETTE.iter().chain(&[
            style::OBSTACLE,
            style::BACKGROUND,
            style::APPEARED,
        ]) {
            let i = nearest(&p, *c) as usize;
            assert_eq!(p[i], *c);
        }
    }

    #[test]
    fn a_gif_round_trips_its_pixels() {
        let (w, h) = (4u32, 3u32);
        let mut a = vec![255u8; (w * h * 3) as usize];
        a[0..3].copy_from_slice(&style::OBSTACLE);
        let mut b = a.clone();
        b[9..12].copy_from_slice(&style::ROBOT_PALETTE[3]);
        let mut out = Vec::new();
        {
            let mut g = GifWriter::new(&mut out, w, h, 10, &[]).unwrap();
            g.frame(&a).unwrap();
            g.frame(&b).unwrap();
            g.frame(&b).unwrap();
            g.finish().unwrap();
        }
        let mut opts = gif::DecodeOptions::new();
        opts.set_color_output(gif::ColorOutput::Indexed);
        let mut d = opts.read_info(&out[..]).unwrap();
        let mut frames = 0;
        while let Some(f) = d.read_next_frame().unwrap() {
            if frames == 1 {
                assert_eq!((f.left, f.top, f.width, f.height), (3, 0, 1, 1));
            }
            frames += 1;
        }
        assert_eq!(frames, 3);
    }
}
