//! 8-bit grey images, the input of every kernel.
//!
//! Row-major, `data[y * width + x]`, pixel centres at integer coordinates
//! (DESIGN.md). Colour frames are converted to luma exactly as `image`'s
//! `to_luma8` does (the luminance weights of the image's primaries, Rec. 709
//! for sRGB, in `f32`), by a vectorised copy of its arithmetic
//! (`luma_from_rgb`): `image`'s own conversion runs per pixel through
//! an `f32` buffer and a `roundf` call and took longer than measuring the
//! frame. An exhaustive test checks the copy against `to_luma8` on all
//! 2²⁴ colours.

use std::path::Path;

use crate::error::MeasureError;

/// An 8-bit single-channel image, row-major without padding (default:
/// 0 × 0, e.g. a buffer to be filled by a `*_into` kernel). Its data is
/// always `width * height` values: the constructors check it.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct GrayImage {
    /// Width in pixels.
    width: usize,
    /// Height in pixels.
    height: usize,
    /// `width * height` luma values, row by row.
    data: Vec<u8>,
}

impl GrayImage {
    /// A `width × height` image filled with `value`.
    pub fn filled(width: usize, height: usize, value: u8) -> Self {
        Self {
            width,
            height,
            data: vec![value; width * height],
        }
    }

    /// Wraps `data`, row by row; [`MeasureError::ImageSize`] when its
    /// length is not `width * height`.
    pub fn from_raw(width: usize, height: usize, data: Vec<u8>) -> Result<Self, MeasureError> {
        if width.checked_mul(height) != Some(data.len()) {
            return Err(MeasureError::ImageSize {
                width,
                height,
                len: data.len(),
            });
        }
        Ok(Self {
            width,
            height,
            data,
        })
    }

    /// Wraps `data` that a kernel of this crate computed for a `width ×
    /// height` image (panics when its length differs: a bug).
    pub(crate) fn from_kernel(width: usize, height: usize, data: Vec<u8>) -> Self {
        assert_eq!(
            data.len(),
            width * height,
            "kernel output of the wrong size"
        );
        Self {
            width,
            height,
            data,
        }
    }

    /// Width in pixels.
    #[inline]
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    #[inline]
    pub fn height(&self) -> usize {
        self.height
    }

    /// The `width * height` luma values, row by row.
    #[inline]
    pub fn data(&self) -> &[u8] {
        &self.data
    }

    /// The luma values, row by row, taken out of the image.
    pub fn into_data(self) -> Vec<u8> {
        self.data
    }

    /// The luma values, to write in place (the size stays).
    #[inline]
    pub fn data_mut(&mut self) -> &mut [u8] {
        &mut self.data
    }

    /// Sets the size to `width × height` and hands the pixel buffer (its
    /// old contents kept) to a `*_into` kernel of this crate, which leaves
    /// it `width * height` values long.
    #[inline]
    pub(crate) fn buffer_for(&mut self, width: usize, height: usize) -> &mut Vec<u8> {
        self.width = width;
        self.height = height;
        &mut self.data
    }

    /// The pixel at column `x`, row `y` (panics when out of bounds: a bug).
    #[inline]
    pub fn get(&self, x: usize, y: usize) -> u8 {
        self.data[y * self.width + x]
    }

    /// Row `y` as a slice.
    #[inline]
    pub fn row(&self, y: usize) -> &[u8] {
        &self.data[y * self.width..(y + 1) * self.width]
    }

    /// Converts any decoded image (RGB, RGBA, grey, 16-bit) to 8-bit luma.
    pub fn from_dynamic(image: &image::DynamicImage) -> Self {
        use image::DynamicImage as D;
        let (width, height) = (image.width() as usize, image.height() as usize);
        let raw = match image {
            D::ImageLuma8(b) => Some((b.as_raw(), Layout::Grey)),
            D::ImageRgb8(b) => Some((b.as_raw(), Layout::Rgb)),
            D::ImageRgba8(b) => Some((b.as_raw(), Layout::Rgba)),
            _ => None,
        };
        if let Some((raw, layout)) = raw {
            let mut data = vec![0; width * height];
            if luma_into(raw, layout, image.color_space(), &mut data) {
                return Self {
                    width,
                    height,
                    data,
                };
            }
        }
        let luma = image.to_luma8();
        Self {
            width,
            height,
            data: luma.into_raw(),
        }
    }

    /// Decodes a PNG or JPEG file (format guessed from its content).
    /// [`FrameLoader`] does the same into reused buffers.
    pub fn load(path: &Path) -> Result<Self, MeasureError> {
        let mut image = Self::default();
        FrameLoader::default().load_into(path, &mut image)?;
        Ok(image)
    }

    /// Whether the 99th percentile of luma ([`LumaStats::p99`]) is below
    /// `level`, without a histogram: the percentile is below `level`
    /// exactly when at most `n − ceil(0.99·n)` pixels reach it (a
    /// vectorised compare-and-count, which stops once more have).
    pub fn p99_below(&self, level: u8) -> bool {
        /// Pixels counted between two looks at the running count.
        const BLOCK: usize = 255 * 256;
        let n = self.data.len();
        let rank = ((0.99 * n.max(1) as f64).ceil() as usize).max(1);
        let allowed = n.max(1) - rank;
        // Stops as soon as more pixels than allowed reach the level: on a
        // frame that is not dark, within its first rows.
        let mut at_or_above = 0;
        for block in self.data.chunks(BLOCK) {
            at_or_above += count_at_or_above(block, level);
            if at_or_above > allowed {
                return false;
            }
        }
        true
    }

    /// Mean luma and the 1st/99th percentile.
    pub fn luma_stats(&self) -> LumaStats {
        // Four interleaved sub-histograms: runs of equal pixels would
        // otherwise serialise the increments of one counter (store to load).
        let mut sub = [[0u64; 256]; 4];
        let mut chunks = self.data.chunks_exact(4);
        for c in &mut chunks {
            for (h, &v) in sub.iter_mut().zip(c) {
                h[usize::from(v)] += 1;
            }
        }
        for &v in chunks.remainder() {
            sub[0][usize::from(v)] += 1;
        }
        let hist: [u64; 256] = std::array::from_fn(|v| sub.iter().map(|h| h[v]).sum());
        let n = self.data.len().max(1) as u64;
        let sum: u64 = hist.iter().enumerate().map(|(v, &c)| v as u64 * c).sum();
        let pct = |q: f64| -> u8 {
            let target = (q * n as f64).ceil().max(1.0) as u64;
            let mut acc = 0u64;
            for (v, &c) in hist.iter().enumerate() {
                acc += c;
                if acc >= target {
                    return v as u8;
                }
            }
            255
        };
        LumaStats {
            mean: sum as f64 / n as f64,
            p01: pct(0.01),
            p99: pct(0.99),
        }
    }
}

/// Summary of an image's brightness.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LumaStats {
    /// Mean luma, 0–255.
    pub mean: f64,
    /// 1st percentile of luma.
    pub p01: u8,
    /// 99th percentile of luma.
    pub p99: u8,
}

/// How many of `data` are at least `level`: counted in bytes over chunks
/// of at most 255 pixels (a byte sum that cannot wrap), which vectorises
/// to byte compares and adds. (Byte lanes summed every 255 rows, and an
/// AVX2 build, measured slower: the compiler vectorised across the rows.)
fn count_at_or_above(data: &[u8], level: u8) -> usize {
    data.chunks(255)
        .map(|c| usize::from(c.iter().fold(0u8, |a, &v| a + u8::from(v >= level))))
        .sum()
}

/// Decodes frames into buffers it keeps: the file's bytes and the decoded
/// pixels are not allocated (and zeroed, and faulted in) again for each
/// frame of the same size. One per thread.
#[derive(Debug, Default)]
pub struct FrameLoader {
    /// The last file's bytes.
    bytes: Vec<u8>,
    /// The last frame as decoded (RGB, RGBA or grey bytes).
    decoded: Vec<u8>,
}

impl FrameLoader {
    /// Empty buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// Decodes the PNG or JPEG file at `path` (format guessed from its
    /// content) into `out` as 8-bit luma, exactly [`GrayImage::from_dynamic`]
    /// of `image`'s decoding. `out`'s buffer is reused.
    pub fn load_into(&mut self, path: &Path, out: &mut GrayImage) -> Result<(), MeasureError> {
        let image_error = |message: String| MeasureError::Image {
            path: path.to_path_buf(),
            message,
        };
        self.bytes.clear();
        std::fs::File::open(path)
            .and_then(|mut f| std::io::Read::read_to_end(&mut f, &mut self.bytes))
            .map_err(|source| MeasureError::Io {
                path: path.to_path_buf(),
                source,
            })?;
        if self.bytes.is_empty() {
            return Err(image_error("empty file".into()));
        }
        let decoder = image::ImageReader::new(std::io::Cursor::new(&self.bytes[..]))
            .with_guessed_format()
            .map_err(|e| image_error(e.to_string()))?
            .into_decoder()
            .map_err(|e| image_error(e.to_string()))?;
        // `image`'s own allocation limit (512 MiB by default), as its
        // `decode` checks it: a corrupt header claiming a huge frame is an
        // error, not an allocation that aborts.
        let total = image::ImageDecoder::total_bytes(&decoder);
        image::Limits::default()
            .reserve(total)
            .map_err(|e| image_error(e.to_string()))?;
        let (w, h) = image::ImageDecoder::dimensions(&decoder);
        let (width, height) = (w as usize, h as usize);
        let Some(layout) = Layout::of(image::ImageDecoder::color_type(&decoder)) else {
            // Other layouts (16-bit, grey with alpha, float): `image`
            // converts.
            let decoded = image::DynamicImage::from_decoder(decoder)
                .map_err(|e| image_error(e.to_string()))?;
            *out = GrayImage::from_dynamic(&decoded);
            return Ok(());
        };
        let bytes = usize::try_from(total).map_err(|e| image_error(e.to_string()))?;
        // Resizing to the same length keeps the old bytes: the decoder
        // overwrites them all.
        self.decoded.resize(bytes, 0);
        image::ImageDecoder::read_image(decoder, &mut self.decoded)
            .map_err(|e| image_error(e.to_string()))?;
        let data = out.buffer_for(width, height);
        data.resize(width * height, 0);
        // `image` takes every decoded frame to be sRGB.
        if !luma_into(&self.decoded, layout, image::metadata::Cicp::SRGB, data) {
            return Err(image_error("image has no sRGB luma weights".into()));
        }
        Ok(())
    }
}

/// The decoded layouts converted here; `image` converts the others.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Layout {
    Grey,
    Rgb,
    Rgba,
}

impl Layout {
    fn of(color: image::ColorType) -> Option<Self> {
        match color {
            image::ColorType::L8 => Some(Self::Grey),
            image::ColorType::Rgb8 => Some(Self::Rgb),
            image::ColorType::Rgba8 => Some(Self::Rgba),
            _ => None,
        }
    }
}

/// The decoded pixels `raw` of `layout` as luma into `out` (one byte a
/// pixel), with the luma weights of colour space `cicp`, as `to_luma8`;
/// false (and `out` unspecified) where `image` gives no weights for it.
fn luma_into(raw: &[u8], layout: Layout, cicp: image::metadata::Cicp, out: &mut [u8]) -> bool {
    if layout == Layout::Grey {
        out.copy_from_slice(&raw[..out.len()]);
        return true;
    }
    let weights = if cicp == image::metadata::Cicp::SRGB {
        srgb_luma_weights()
    } else {
        luma_weights(cicp)
    };
    let Some(weights) = weights else {
        return false;
    };
    luma_from_rgb(raw, layout == Layout::Rgba, weights, out);
    true
}

/// The weights `image` converts RGB to luma with in colour space `cicp`
/// (its luminance coefficients, derived from the primaries), read from
/// `image` itself: the luma of unit red, green and blue in `f32`, where its
/// arithmetic is `0 + 1·w`, exact. `None` where `image` cannot take an RGB
/// image into that space (the caller then lets `image` convert).
fn luma_weights(cicp: image::metadata::Cicp) -> Option<[f32; 3]> {
    let units = vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
    let mut probe = image::Rgb32FImage::from_raw(3, 1, units)?;
    probe.set_color_space(cicp).ok()?;
    let luma = image::DynamicImage::ImageRgb32F(probe).to_luma32f();
    let w = [luma.as_raw()[0], luma.as_raw()[1], luma.as_raw()[2]];
    w.iter().all(|w| w.is_finite()).then_some(w)
}

/// [`luma_weights`] of sRGB, read once.
fn srgb_luma_weights() -> Option<[f32; 3]> {
    static WEIGHTS: std::sync::OnceLock<Option<[f32; 3]>> = std::sync::OnceLock::new();
    *WEIGHTS.get_or_init(|| luma_weights(image::metadata::Cicp::SRGB))
}

/// `acc + a·b` as `image` computes it: fused where it is compiled with
/// FMA (x86 with the `fma` target feature, AArch64 with NEON), else a
/// product and a sum.
#[inline(always)]
fn multiply_accumulate(acc: f32, a: f32, b: f32) -> f32 {
    #[cfg(any(
        all(
            any(target_arch = "x86", target_arch = "x86_64"),
            target_feature = "fma"
        ),
        all(target_arch = "aarch64", target_feature = "neon")
    ))]
    {
        a.mul_add(b, acc)
    }
    #[cfg(not(any(
        all(
            any(target_arch = "x86", target_arch = "x86_64"),
            target_feature = "fma"
        ),
        all(target_arch = "aarch64", target_feature = "neon")
    )))]
    {
        acc + a * b
    }
}

simd_dispatch! {
    /// Luma of the pixels of `raw` (red, green, blue and, with `alpha`, an
    /// alpha byte each, which is ignored) into `out`, one byte a pixel, bit for bit what
    /// `image`'s `to_luma8` gives with the luminance `weights`: each
    /// component scaled by `1/255`, the weighted sum accumulated in `f32`
    /// (red, green, blue), times 255, rounded half away from zero.
    pub(crate) fn luma_from_rgb(raw: &[u8], alpha: bool, weights: [f32; 3], out: &mut [u8]);
    avx512: luma_from_rgb_any(raw, alpha, weights, out);
    avx2: luma_from_rgb_any(raw, alpha, weights, out);
    portable: luma_from_rgb_any(raw, alpha, weights, out);
}

/// [`luma_from_rgb`]'s loops (each build its own, vectorised by LLVM).
#[inline(always)]
pub(crate) fn luma_from_rgb_any(raw: &[u8], alpha: bool, weights: [f32; 3], out: &mut [u8]) {
    if alpha {
        luma_of_pixels::<4>(raw, weights, out)
    } else {
        luma_of_pixels::<3>(raw, weights, out)
    }
}

/// [`luma_from_rgb`] with `C` bytes a pixel.
#[inline(always)]
fn luma_of_pixels<const C: usize>(raw: &[u8], [wr, wg, wb]: [f32; 3], out: &mut [u8]) {
    /// `image`'s scale from `u8` to `[0, 1]`.
    const R: f32 = 1.0 / u8::MAX as f32;
    for (px, o) in raw.chunks_exact(C).zip(out.iter_mut()) {
        let mut l = 0.0;
        l = multiply_accumulate(l, px[0] as f32 * R, wr);
        l = multiply_accumulate(l, px[1] as f32 * R, wg);
        l = multiply_accumulate(l, px[2] as f32 * R, wb);
        *o = round_to_u8(l * u8::MAX as f32);
    }
}

/// `x.round() as u8` for `x ≥ 0` (not NaN), in integer lane operations
/// that vectorise: LLVM keeps a saturating float-to-integer cast scalar,
/// and `round` is a `roundf` call where SSE4.1 is not enabled. Adding the
/// largest `f32` below ½ and truncating rounds halves up and nothing else
/// (LLVM's own expansion of `round`); the truncation of `y` in
/// `[½, 255]` is its mantissa (with the implicit bit) shifted right by
/// `150 − biased exponent` (below 1 that is 24 or more, giving 0).
#[inline(always)]
fn round_to_u8(x: f32) -> u8 {
    let y = (x + 0.499_999_97).min(u8::MAX as f32);
    let bits = y.to_bits();
    let mantissa = (bits & 0x7f_ffff) | 0x80_0000;
    let shift = 150u32.saturating_sub(bits >> 23).min(31);
    (mantissa >> shift) as u8
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A PNG signature, an IHDR chunk for a `w × h` RGB image of
    /// `bit_depth` bits a channel, the first bytes of its data and IEND.
    fn huge_png_header(w: u32, h: u32, bit_depth: u8) -> Vec<u8> {
        fn crc32(bytes: &[u8]) -> u32 {
            let mut c = !0u32;
            for &b in bytes {
                c ^= u32::from(b);
                for _ in 0..8 {
                    c = if c & 1 != 0 {
                        0xedb8_8320 ^ (c >> 1)
                    } else {
                        c >> 1
                    };
                }
            }
            !c
        }
        let chunk = |kind: &[u8; 4], data: &[u8]| {
            let mut body = kind.to_vec();
            body.extend_from_slice(data);
            let mut out = (data.len() as u32).to_be_bytes().to_vec();
            out.extend_from_slice(&body);
            out.extend_from_slice(&crc32(&body).to_be_bytes());
            out
        };
        let mut ihdr = w.to_be_bytes().to_vec();
        ihdr.extend_from_slice(&h.to_be_bytes());
        ihdr.extend_from_slice(&[bit_depth, 2, 0, 0, 0]);
        let mut png = vec![0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];
        png.extend(chunk(b"IHDR", &ihdr));
        // The start of a zlib stream: enough for the decoder to open.
        png.extend(chunk(b"IDAT", &[0x78, 0x9c]));
        png.extend(chunk(b"IEND", &[]));
        png
    }

    /// `FrameLoader` reusing its buffers across files of other sizes and
    /// layouts (JPEG and PNG: RGB, RGBA, grey, 16-bit RGB) gives what
    /// `image` decodes, converted by `from_dynamic`; a missing, empty or
    /// corrupt file, or one whose header claims a frame beyond `image`'s
    /// allocation limit, is an error naming it.
    #[test]
    fn frame_loader_matches_image_decoding() {
        let dir = tempfile::tempdir().unwrap();
        let pattern = |x: u32, y: u32, c: u32| ((x * 7 + y * 13 + c * 91) % 256) as u8;
        let rgb = image::RgbImage::from_fn(37, 21, |x, y| {
            image::Rgb([pattern(x, y, 0), pattern(x, y, 1), pattern(x, y, 2)])
        });
        let files = [
            ("a.jpg", image::DynamicImage::ImageRgb8(rgb.clone())),
            (
                "b.png",
                image::DynamicImage::ImageRgba8(image::RgbaImage::from_fn(12, 50, |x, y| {
                    image::Rgba([pattern(x, y, 0), pattern(x, y, 1), 9, pattern(x, y, 3)])
                })),
            ),
            ("c.png", image::DynamicImage::ImageRgb8(rgb)),
            (
                "d.png",
                image::DynamicImage::ImageLuma8(image::GrayImage::from_fn(40, 3, |x, y| {
                    image::Luma([pattern(x, y, 0)])
                })),
            ),
            (
                "e.png",
                image::DynamicImage::ImageRgb16(image::ImageBuffer::from_fn(5, 6, |x, y| {
                    image::Rgb([x as u16 * 9000, y as u16 * 7000, 300])
                })),
            ),
        ];
        let mut loader = FrameLoader::new();
        let mut out = GrayImage::default();
        for (name, img) in &files {
            let path = dir.path().join(name);
            img.save(&path).unwrap();
            let expected = GrayImage::from_dynamic(
                &image::load_from_memory(&std::fs::read(&path).unwrap()).unwrap(),
            );
            loader.load_into(&path, &mut out).unwrap();
            assert_eq!(out, expected, "{name}");
            assert_eq!(GrayImage::load(&path).unwrap(), expected, "{name}");
        }
        let empty = dir.path().join("empty.png");
        std::fs::write(&empty, b"").unwrap();
        let corrupt = dir.path().join("corrupt.jpg");
        std::fs::write(&corrupt, b"\xff\xd8\xff\xe0 not a jpeg").unwrap();
        // A PNG whose header claims 60 000 × 60 000 RGB pixels (10.8 GB).
        let huge = dir.path().join("huge.png");
        std::fs::write(&huge, huge_png_header(60_000, 60_000, 8)).unwrap();
        // The same at 16 bits a channel, which `image` converts.
        let huge16 = dir.path().join("huge16.png");
        std::fs::write(&huge16, huge_png_header(60_000, 60_000, 16)).unwrap();
        let paths = [
            dir.path().join("missing.png"),
            empty,
            corrupt,
            huge.clone(),
            huge16.clone(),
        ];
        for path in paths {
            let err = loader.load_into(&path, &mut out).unwrap_err().to_string();
            assert!(err.contains(&path.display().to_string()), "{err}");
            if path == huge || path == huge16 {
                // `image`'s allocation limit, before any buffer is sized.
                assert!(err.contains("Memory limit exceeded"), "{err}");
            }
        }
    }

    /// The vectorised luma against `image`'s `to_luma8` on every RGB
    /// colour (2²⁴ pixels), in the dispatched and the portable build, and
    /// with an alpha channel.
    #[test]
    fn luma_matches_image_on_every_colour() {
        let rgb: Vec<u8> = (0u32..1 << 24)
            .flat_map(|c| [(c >> 16) as u8, (c >> 8) as u8, c as u8])
            .collect();
        let buffer = image::RgbImage::from_raw(4096, 4096, rgb).unwrap();
        let dynamic = image::DynamicImage::ImageRgb8(buffer);
        let expected = dynamic.to_luma8().into_raw();
        let ours = GrayImage::from_dynamic(&dynamic);
        assert_eq!((ours.width, ours.height), (4096, 4096));
        let first_diff = |d: &[u8]| d.iter().zip(&expected).position(|(a, b)| a != b);
        assert_eq!(first_diff(&ours.data), None);
        let weights = luma_weights(dynamic.color_space()).unwrap();
        let image::DynamicImage::ImageRgb8(buffer) = &dynamic else {
            unreachable!()
        };
        let mut portable = vec![0; expected.len()];
        luma_from_rgb_any(buffer.as_raw(), false, weights, &mut portable);
        assert_eq!(first_diff(&portable), None);
        let rgba = image::DynamicImage::ImageRgba8(dynamic.to_rgba8());
        assert_eq!(first_diff(&GrayImage::from_dynamic(&rgba).data), None);
        assert_eq!(rgba.to_luma8().into_raw(), expected);
    }

    /// A colour space with other primaries takes its own weights, still
    /// equal to `image`'s conversion.
    #[test]
    fn luma_follows_the_colour_space() {
        let rgb: Vec<u8> = (0u32..1 << 16)
            .flat_map(|c| [(c >> 8) as u8, c as u8, (c * 7) as u8])
            .collect();
        let mut buffer = image::RgbImage::from_raw(256, 256, rgb).unwrap();
        buffer
            .set_color_space(image::metadata::Cicp::DISPLAY_P3)
            .unwrap();
        let dynamic = image::DynamicImage::ImageRgb8(buffer);
        let srgb = luma_weights(image::metadata::Cicp::SRGB).unwrap();
        assert_ne!(luma_weights(dynamic.color_space()).unwrap(), srgb);
        assert_eq!(
            GrayImage::from_dynamic(&dynamic).data,
            dynamic.to_luma8().into_raw()
        );
    }

    /// Small valid frames in every layout the loader reads: JPEG, PNG
    /// RGB, RGBA, grey and 16-bit RGB.
    fn encoded_frames() -> Vec<Vec<u8>> {
        let pattern = |x: u32, y: u32| ((x * 29 + y * 17) % 256) as u8;
        let rgb = image::RgbImage::from_fn(23, 11, |x, y| {
            image::Rgb([pattern(x, y), pattern(y, x), 77])
        });
        let images = [
            (
                image::DynamicImage::ImageRgb8(rgb.clone()),
                image::ImageFormat::Jpeg,
            ),
            (image::DynamicImage::ImageRgb8(rgb), image::ImageFormat::Png),
            (
                image::DynamicImage::ImageRgba8(image::RgbaImage::from_fn(9, 14, |x, y| {
                    image::Rgba([pattern(x, y), 3, 200, pattern(y, x)])
                })),
                image::ImageFormat::Png,
            ),
            (
                image::DynamicImage::ImageLuma8(image::GrayImage::from_fn(31, 5, |x, y| {
                    image::Luma([pattern(x, y)])
                })),
                image::ImageFormat::Png,
            ),
            (
                image::DynamicImage::ImageRgb16(image::ImageBuffer::from_fn(6, 7, |x, y| {
                    image::Rgb([x as u16 * 9000, y as u16 * 7000, 300])
                })),
                image::ImageFormat::Png,
            ),
        ];
        images
            .iter()
            .map(|(img, format)| {
                let mut bytes = std::io::Cursor::new(Vec::new());
                img.write_to(&mut bytes, *format).unwrap();
                bytes.into_inner()
            })
            .collect()
    }

    /// Loads `bytes` as a frame file: an error, or a frame whose buffer
    /// holds exactly its pixels.
    fn load_bytes(loader: &mut FrameLoader, dir: &Path, bytes: &[u8]) -> Result<(), TestCaseError> {
        let path = dir.join("frame.png");
        std::fs::write(&path, bytes).unwrap();
        let mut out = GrayImage::default();
        match loader.load_into(&path, &mut out) {
            Ok(()) => prop_assert_eq!(out.data.len(), out.width * out.height),
            Err(e) => prop_assert!(e.to_string().contains("frame.png"), "{}", e),
        }
        Ok(())
    }

    proptest! {
        #![proptest_config(crate::fuzz::config(64))]

        /// Valid frames cut short, with bytes changed, or both: an error
        /// naming the file or a frame, never a panic or an abort.
        #[test]
        fn fuzz_frame_loader_on_truncated_and_changed_frames(
            which in 0usize..5,
            cut in any::<proptest::sample::Index>(),
            truncate in any::<bool>(),
            changes in proptest::collection::vec((any::<proptest::sample::Index>(), any::<u8>()), 0..6),
        ) {
            let mut bytes = encoded_frames().swap_remove(which);
            for (at, v) in changes {
                let i = at.index(bytes.len());
                bytes[i] = v;
            }
            if truncate {
                bytes.truncate(cut.index(bytes.len()));
            }
            let dir = tempfile::tempdir().unwrap();
            load_bytes(&mut FrameLoader::new(), dir.path(), &bytes)?;
        }

        /// Random bytes, some behind a PNG or JPEG signature.
        #[test]
        fn fuzz_frame_loader_on_random_bytes(
            prefix in proptest::sample::select(vec![
                &b""[..],
                &b"\x89PNG\r\n\x1a\n"[..],
                &b"\xff\xd8\xff"[..],
            ]),
            tail in proptest::collection::vec(any::<u8>(), 0..512),
        ) {
            let mut bytes = prefix.to_vec();
            bytes.extend(tail);
            let dir = tempfile::tempdir().unwrap();
            load_bytes(&mut FrameLoader::new(), dir.path(), &bytes)?;
        }
    }

    proptest! {
        /// The vectorised count against counting one by one.
        #[test]
        fn count_at_or_above_matches_naive(
            data in proptest::collection::vec(any::<u8>(), 0..20_000), level in any::<u8>()
        ) {
            let naive = data.iter().filter(|&&v| v >= level).count();
            prop_assert_eq!(count_at_or_above(&data, level), naive);
        }
    }

    /// Every byte counted: each chunk's byte count reaches 255.
    #[test]
    fn count_at_or_above_full_lanes() {
        let data = vec![200u8; 255 * 32 * 2 + 7];
        assert_eq!(count_at_or_above(&data, 0), data.len());
        assert_eq!(count_at_or_above(&data, 200), data.len());
        assert_eq!(count_at_or_above(&data, 201), 0);
    }

    proptest! {
        /// The histogram statistics against sorting: the q-quantile is the
        /// smallest value with at least ceil(q·n) pixels at or below it.
        #[test]
        fn luma_stats_match_sorting(data in proptest::collection::vec(any::<u8>(), 1..600)) {
            let n = data.len();
            let img = GrayImage::from_raw(n, 1, data.clone()).unwrap();
            let s = img.luma_stats();
            let mut sorted = data.clone();
            sorted.sort_unstable();
            let rank = |q: f64| ((q * n as f64).ceil().max(1.0) as usize) - 1;
            prop_assert_eq!(s.p01, sorted[rank(0.01)]);
            prop_assert_eq!(s.p99, sorted[rank(0.99)]);
            let mean = data.iter().map(|&v| f64::from(v)).sum::<f64>() / n as f64;
            prop_assert!((s.mean - mean).abs() < 1e-9);
            for level in [0u8, 1, s.p99, s.p99.saturating_add(1), 12, 255] {
                prop_assert_eq!(img.p99_below(level), s.p99 < level, "level {}", level);
            }
        }
    }

    /// Frames of several counting blocks, with the bright pixels that
    /// decide it around the 1 % bound and placed first, last or spread:
    /// the early stop gives the histogram's answer.
    #[test]
    fn p99_below_over_many_blocks_matches_the_histogram() {
        let n = 640 * 360;
        let allowed = n - (0.99 * n as f64).ceil() as usize;
        for bright in [allowed - 1, allowed, allowed + 1, allowed + 2] {
            for place in 0..3 {
                let mut data = vec![5u8; n];
                for i in 0..bright {
                    let at = match place {
                        0 => i,
                        1 => n - 1 - i,
                        _ => i * (n / bright),
                    };
                    data[at] = 40;
                }
                let img = GrayImage::from_raw(640, 360, data).unwrap();
                let p99 = img.luma_stats().p99;
                for level in [12u8, 40, 41] {
                    assert_eq!(
                        img.p99_below(level),
                        p99 < level,
                        "{bright} bright, place {place}, level {level}"
                    );
                }
            }
        }
    }
}
