//! `report.html`: one page with inline CSS, the report's tables, the plots as
//! inline SVG and the worst frames as small inline JPEG thumbnails (`data:`
//! URIs), each a link to its full-size PNG under `overlays/`. The page shows
//! everything without other files; the full-size overlays behind the links
//! are the only files it refers to.

use std::fmt::Write as _;

use image::codecs::jpeg::JpegEncoder;
use image::imageops::FilterType;
use image::{ExtendedColorType, ImageEncoder, ImageFormat};

use super::figures::Plot;
use super::schema::{OverlayImage, Report, ScenarioRun};
use super::tables::{Table, sections};
use crate::EvalError;

/// Width of an overlay thumbnail, px: a quarter of a 1080p frame, legible in
/// a page column; narrower overlays keep their size.
pub const THUMBNAIL_WIDTH_PX: u32 = 480;

/// JPEG quality of the thumbnails (1–100): at 80 the drawn lines and the
/// legend stay legible at a few tens of kB per thumbnail.
pub const THUMBNAIL_JPEG_QUALITY: u8 = 80;

impl Table {
    /// The table in HTML, every cell escaped.
    pub(super) fn html(&self) -> String {
        let mut s = String::from("<table>\n<tr>");
        for h in &self.header {
            s.push_str(&format!("<th>{}</th>", html_escape(h)));
        }
        s.push_str("</tr>\n");
        for r in &self.rows {
            s.push_str("<tr>");
            for c in r {
                s.push_str(&format!("<td>{}</td>", html_escape(c)));
            }
            s.push_str("</tr>\n");
        }
        s.push_str("</table>\n");
        s
    }
}

/// Escapes text for HTML element content and double-quoted attributes.
fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// An overlay's thumbnail for `report.html`.
#[derive(Debug, Clone, PartialEq)]
pub struct Thumbnail {
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// JPEG bytes.
    pub jpeg: Vec<u8>,
}

/// Scales the overlay's PNG to [`THUMBNAIL_WIDTH_PX`] wide (never up,
/// aspect kept) and encodes it as JPEG at [`THUMBNAIL_JPEG_QUALITY`].
pub fn thumbnail(overlay: &OverlayImage) -> Result<Thumbnail, EvalError> {
    let err = |source| EvalError::Image {
        path: overlay.relative_path().into(),
        source,
    };
    let full = image::load_from_memory_with_format(&overlay.png, ImageFormat::Png)
        .map_err(err)?
        .to_rgb8();
    let (w, h) = full.dimensions();
    let small = if w > THUMBNAIL_WIDTH_PX {
        let height = (f64::from(h) * f64::from(THUMBNAIL_WIDTH_PX) / f64::from(w)).round() as u32;
        image::imageops::resize(
            &full,
            THUMBNAIL_WIDTH_PX,
            height.max(1),
            FilterType::Triangle,
        )
    } else {
        full
    };
    let mut jpeg = Vec::new();
    JpegEncoder::new_with_quality(&mut jpeg, THUMBNAIL_JPEG_QUALITY)
        .write_image(
            small.as_raw(),
            small.width(),
            small.height(),
            ExtendedColorType::Rgb8,
        )
        .map_err(err)?;
    Ok(Thumbnail {
        width: small.width(),
        height: small.height(),
        jpeg,
    })
}

/// Strips an XML declaration so the SVG can sit inline in HTML.
fn inline_svg(svg: &str) -> &str {
    match svg.find("<svg") {
        Some(at) => &svg[at..],
        None => svg,
    }
}

/// `report.html`: inline CSS and SVG, each overlay as a JPEG thumbnail
/// ([`thumbnail`]) linking to [`OverlayImage::relative_path`].
pub fn html(
    report: &Report,
    runs: &[ScenarioRun],
    plots: &[Plot],
    overlays: &[OverlayImage],
) -> Result<String, EvalError> {
    let mut h = String::from(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>tireeye eval report</title>\n\
         <style>\nbody{font-family:sans-serif;margin:2em;max-width:1400px}\n\
         table{border-collapse:collapse;margin:0.5em 0 1.5em}\n\
         th,td{border:1px solid #bbb;padding:3px 8px;text-align:right}\n\
         th{background:#eee}td:first-child,th:first-child{text-align:left}\n\
         .plots{display:flex;flex-wrap:wrap;gap:1em}\nfigure{margin:0}\nimg{max-width:100%}\n</style>\n</head>\n<body>\n",
    );
    let _ = writeln!(
        h,
        "<h1>tireeye eval report</h1>\n<p>{} {}</p>",
        html_escape(&report.tool),
        html_escape(&report.version)
    );
    for (heading, text, table) in sections(report, runs) {
        let _ = writeln!(h, "<h2>{}</h2>", html_escape(&heading));
        if !text.is_empty() {
            let _ = writeln!(h, "<p>{}</p>", html_escape(&text));
        }
        h.push_str(&table.html());
    }
    h.push_str("<h2>Plots</h2>\n<div class=\"plots\">\n");
    for p in plots {
        let _ = writeln!(
            h,
            "<figure>\n{}\n<figcaption>{}</figcaption>\n</figure>",
            inline_svg(&p.svg),
            html_escape(&p.title)
        );
    }
    h.push_str("</div>\n");
    if !overlays.is_empty() {
        h.push_str(
            "<h2>Worst frames</h2>\n<p>Thumbnails; each links to its full-size overlay.</p>\n",
        );
        for o in overlays {
            let t = thumbnail(o)?;
            let _ = writeln!(
                h,
                "<figure><a href=\"{}\"><img alt=\"{}\" width=\"{}\" height=\"{}\" \
                 src=\"data:image/jpeg;base64,{}\"></a><figcaption>{}</figcaption></figure>",
                html_escape(&o.relative_path()),
                html_escape(&o.caption),
                t.width,
                t.height,
                base64::encode(&t.jpeg),
                html_escape(&o.caption)
            );
        }
    }
    h.push_str("</body>\n</html>\n");
    Ok(h)
}
