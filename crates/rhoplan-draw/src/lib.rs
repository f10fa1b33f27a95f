//! Drawing shared by the `rhoplan` command and the measurement programs (`rhoplan-bench`): the
//! one embedded font, and a [`Chart`] drawn twice, as SVG text and as PNG bytes. It writes no
//! file: callers store the bytes their own way (atomically, as the command does).

pub mod font;

use std::fmt::Debug;

use plotters::coord::Shift;
use plotters::prelude::*;

/// A chart that can be drawn on any plotters backend.
pub trait Chart {
    /// Draw on `root`, already filled white.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()>;
}

/// A plotters drawing error as an [`anyhow::Error`].
pub fn drawing<E: Debug>(e: E) -> anyhow::Error {
    anyhow::anyhow!("drawing failed: {e:?}")
}

/// A chart drawn as SVG and as PNG.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rendered {
    /// The SVG document.
    pub svg: String,
    /// The PNG file (8-bit RGB).
    pub png: Vec<u8>,
}

/// Draw `chart` at `size` pixels (width, height) on white, as SVG and as PNG, with the
/// embedded font registered.
pub fn render(size: (u32, u32), chart: &impl Chart) -> anyhow::Result<Rendered> {
    font::ensure_registered();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(drawing)?;
        chart.draw(&root)?;
        root.present().map_err(drawing)?;
    }
    let mut pixels = vec![255u8; size.0 as usize * size.1 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, size).into_drawing_area();
        root.fill(&WHITE).map_err(drawing)?;
        chart.draw(&root)?;
        root.present().map_err(drawing)?;
    }
    let mut png_bytes = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut png_bytes, size.0, size.1);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header()?;
        writer.write_image_data(&pixels)?;
        writer.finish()?;
    }
    Ok(Rendered {
        svg,
        png: png_bytes,
    })
}

/// A tick label of a log axis: whole numbers without decimals, those from 1 to 10 with one,
/// smaller ones with two.
pub fn log_tick(v: f64) -> String {
    if v >= 10.0 {
        format!("{v:.0}")
    } else if v >= 1.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Cross;

    impl Chart for Cross {
        fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()> {
            root.draw(&PathElement::new(vec![(0, 0), (9, 9)], BLACK))
                .map_err(drawing)?;
            root.draw(&Text::new("ρ", (2, 2), (font::FAMILY, 8)))
                .map_err(drawing)
        }
    }

    #[test]
    fn a_chart_renders_as_svg_and_png() {
        let r = render((10, 10), &Cross).unwrap();
        assert!(r.svg.starts_with("<svg"), "{}", &r.svg[..20]);
        assert!(r.svg.contains("ρ"));
        assert_eq!(&r.png[1..4], b"PNG");
        assert!(r.png.len() > 50);
    }

    #[test]
    fn log_ticks_keep_the_digits_they_need() {
        assert_eq!(log_tick(120.0), "120");
        assert_eq!(log_tick(2.5), "2.5");
        assert_eq!(log_tick(0.125), "0.12");
    }
}
