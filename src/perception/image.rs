//! The image sent to the VLM: read a PNG or JPEG, refuse anything else and
//! anything absurdly large *before* decoding (dimensions come from the header,
//! the decoder runs under `image::Limits`, so an image bomb cannot allocate
//! gigabytes), apply the optional crop, downscale so the longest side is at
//! most [`MAX_SIDE_PX`] (fast_image_resize, SIMD), encode it as JPEG
//! (jpeg-encoder) in a base64 data URL. Keeps the frame
//! geometry (original size, crop, size actually sent) that the camera mapping
//! needs. Reading the file is the only I/O; this module must not talk to the
//! network or interpret the picture.

use base64::Engine;
use fast_image_resize as fr;
use image::{DynamicImage, ImageFormat, ImageReader, Limits};
use serde::Serialize;
use std::io::Cursor;
use std::path::Path;

/// Longest side of the image sent to Molmo (its preprocessing works on
/// crops of about this size; larger only costs bandwidth).
pub const MAX_SIDE_PX: u32 = 1008;
/// Largest width or height accepted (a 16K frame; cameras are far below).
pub const MAX_DIM_PX: u32 = 16_384;
/// Largest pixel count accepted (100 megapixels).
pub const MAX_PIXELS: u64 = 100_000_000;
/// Largest file accepted.
pub const MAX_FILE_BYTES: u64 = 64 * 1024 * 1024;
/// Most memory the decoder may allocate.
pub const MAX_DECODE_ALLOC_BYTES: u64 = 512 * 1024 * 1024;
/// JPEG quality of a re-encoded image.
pub const JPEG_QUALITY: u8 = 90;

/// A rectangle of the original image, in pixels from its top-left corner.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Crop {
    pub x_px: u32,
    pub y_px: u32,
    pub width_px: u32,
    pub height_px: u32,
}

impl Crop {
    /// The whole of a `width_px` × `height_px` image.
    pub fn whole(width_px: u32, height_px: u32) -> Crop {
        Crop {
            x_px: 0,
            y_px: 0,
            width_px,
            height_px,
        }
    }
}

impl std::str::FromStr for Crop {
    type Err = String;
    /// `X,Y,W,H` in pixels.
    fn from_str(s: &str) -> Result<Crop, String> {
        let v: Vec<u32> = s
            .split(',')
            .map(|p| p.trim().parse::<u32>())
            .collect::<Result<_, _>>()
            .map_err(|_| format!("crop must be X,Y,W,H in whole pixels, found {s:?}"))?;
        match v.as_slice() {
            [x, y, w, h] if *w > 0 && *h > 0 => Ok(Crop {
                x_px: *x,
                y_px: *y,
                width_px: *w,
                height_px: *h,
            }),
            _ => Err(format!("crop must be X,Y,W,H with W, H > 0, found {s:?}")),
        }
    }
}

/// Where the sent image came from: what a point in it means in the original.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FrameGeometry {
    /// Size of the image file as read.
    pub original_px: [u32; 2],
    /// The crop applied (the whole image when none was asked for).
    pub crop: Crop,
    /// Size of the image actually sent (after crop and downscale).
    pub sent_px: [u32; 2],
}

impl FrameGeometry {
    /// Image percent of the sent image → pixel of the original image.
    pub fn original_px_of(&self, x_pct: f64, y_pct: f64) -> [f64; 2] {
        [
            self.crop.x_px as f64 + x_pct / 100.0 * self.crop.width_px as f64,
            self.crop.y_px as f64 + y_pct / 100.0 * self.crop.height_px as f64,
        ]
    }
}

/// An image ready to attach to a request.
#[derive(Clone)]
pub struct PreparedImage {
    pub geometry: FrameGeometry,
    /// `data:image/jpeg;base64,…` (or png when sent unchanged).
    pub data_url: String,
}

impl std::fmt::Debug for PreparedImage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PreparedImage")
            .field("geometry", &self.geometry)
            .field("data_url_bytes", &self.data_url.len())
            .finish()
    }
}

/// Why an image was refused. The message names what to fix.
#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    #[error("cannot read: {0}")]
    Io(#[from] std::io::Error),
    #[error("{0}")]
    Refused(String),
    #[error("cannot decode: {0}")]
    Decode(#[from] image::ImageError),
    #[error("cannot re-encode the image to send it: {0}")]
    Encode(String),
}

/// Read, check, crop, downscale and encode an image file.
pub fn load_image(path: &Path, crop: Option<Crop>) -> Result<PreparedImage, ImageError> {
    let len = std::fs::metadata(path)?.len();
    if len > MAX_FILE_BYTES {
        return Err(ImageError::Refused(format!(
            "{len} bytes is more than the {MAX_FILE_BYTES} accepted"
        )));
    }
    let bytes = std::fs::read(path)?;
    prepare_image(&bytes, crop)
}

/// Check, crop, downscale and encode image bytes (PNG or JPEG only).
pub fn prepare_image(bytes: &[u8], crop: Option<Crop>) -> Result<PreparedImage, ImageError> {
    let format = match image::guess_format(bytes) {
        Ok(f @ (ImageFormat::Png | ImageFormat::Jpeg)) => f,
        _ => {
            return Err(ImageError::Refused(
                "not a PNG or JPEG image (only those two are accepted)".into(),
            ))
        }
    };
    // The header alone (no pixel buffer), so the refusal can say the size.
    let (w, h) = ImageReader::with_format(Cursor::new(bytes), format).into_dimensions()?;
    check_size(w, h)?;
    let crop = match crop {
        Some(c) => check_crop(c, w, h)?,
        None => Crop::whole(w, h),
    };
    let img = reader(bytes, format).decode()?;
    let whole = crop.x_px == 0 && crop.y_px == 0 && crop.width_px == w && crop.height_px == h;
    let (tw, th) = target_size(crop.width_px, crop.height_px);
    let geometry = FrameGeometry {
        original_px: [w, h],
        crop,
        sent_px: [tw, th],
    };
    if whole && (tw, th) == (w, h) {
        // Small enough and uncropped: send the file's own bytes.
        let mime = if format == ImageFormat::Png {
            "png"
        } else {
            "jpeg"
        };
        return Ok(PreparedImage {
            geometry,
            data_url: data_url(mime, bytes),
        });
    }
    let rgb = DynamicImage::ImageRgb8(img.into_rgb8());
    let sent = if (tw, th) == (crop.width_px, crop.height_px) {
        rgb.crop_imm(crop.x_px, crop.y_px, crop.width_px, crop.height_px)
    } else {
        let mut dst = DynamicImage::new(tw, th, image::ColorType::Rgb8);
        let options = fr::ResizeOptions::new()
            .resize_alg(fr::ResizeAlg::Convolution(fr::FilterType::Bilinear))
            .crop(
                crop.x_px as f64,
                crop.y_px as f64,
                crop.width_px as f64,
                crop.height_px as f64,
            );
        fr::Resizer::new()
            .resize(&rgb, &mut dst, &options)
            .map_err(|e| ImageError::Encode(e.to_string()))?;
        dst
    };
    let mut jpeg = Vec::with_capacity((tw as usize * th as usize) / 4);
    let (w16, h16) = (
        u16::try_from(tw).map_err(|e| ImageError::Encode(e.to_string()))?,
        u16::try_from(th).map_err(|e| ImageError::Encode(e.to_string()))?,
    );
    jpeg_encoder::Encoder::new(&mut jpeg, JPEG_QUALITY)
        .encode(sent.as_bytes(), w16, h16, jpeg_encoder::ColorType::Rgb)
        .map_err(|e| ImageError::Encode(e.to_string()))?;
    Ok(PreparedImage {
        geometry,
        data_url: data_url("jpeg", &jpeg),
    })
}

fn reader(bytes: &[u8], format: ImageFormat) -> ImageReader<Cursor<&[u8]>> {
    let mut limits = Limits::default();
    limits.max_image_width = Some(MAX_DIM_PX);
    limits.max_image_height = Some(MAX_DIM_PX);
    limits.max_alloc = Some(MAX_DECODE_ALLOC_BYTES);
    let mut r = ImageReader::with_format(Cursor::new(bytes), format);
    r.limits(limits);
    r
}

fn check_size(w: u32, h: u32) -> Result<(), ImageError> {
    if w == 0 || h == 0 || w > MAX_DIM_PX || h > MAX_DIM_PX || w as u64 * h as u64 > MAX_PIXELS {
        return Err(ImageError::Refused(format!(
            "{w}x{h} pixels is not a camera frame (at most {MAX_DIM_PX} px a side, {MAX_PIXELS} pixels)"
        )));
    }
    Ok(())
}

fn check_crop(c: Crop, w: u32, h: u32) -> Result<Crop, ImageError> {
    let fits = c.width_px > 0
        && c.height_px > 0
        && c.x_px as u64 + c.width_px as u64 <= w as u64
        && c.y_px as u64 + c.height_px as u64 <= h as u64;
    if !fits {
        return Err(ImageError::Refused(format!(
            "--crop {},{},{},{} does not fit inside the {w}x{h} image",
            c.x_px, c.y_px, c.width_px, c.height_px
        )));
    }
    Ok(c)
}

/// Keep the aspect ratio; longest side at most [`MAX_SIDE_PX`], never upscale.
pub fn target_size(w: u32, h: u32) -> (u32, u32) {
    let longest = w.max(h);
    if longest <= MAX_SIDE_PX {
        return (w, h);
    }
    let s = MAX_SIDE_PX as f64 / longest as f64;
    let scale = |v: u32| ((v as f64 * s).round() as u32).clamp(1, MAX_SIDE_PX);
    (scale(w), scale(h))
}

fn data_url(mime: &str, bytes: &[u8]) -> String {
    let b64 = base64::engine::general_purpose::STANDARD.encode(bytes);
    format!("data:image/{mime};base64,{b64}")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn png(w: u32, h: u32) -> Vec<u8> {
        let img = image::RgbImage::from_pixel(w, h, image::Rgb([10, 200, 30]));
        let mut out = Vec::new();
        DynamicImage::ImageRgb8(img)
            .write_to(&mut Cursor::new(&mut out), ImageFormat::Png)
            .unwrap();
        out
    }

    #[test]
    fn small_png_is_sent_unchanged() {
        let bytes = png(64, 48);
        let p = prepare_image(&bytes, None).unwrap();
        assert_eq!(p.geometry.sent_px, [64, 48]);
        assert!(p.data_url.starts_with("data:image/png;base64,"));
    }

    #[test]
    fn large_image_is_downscaled_and_cropped() {
        let bytes = png(2016, 1000);
        let p = prepare_image(&bytes, None).unwrap();
        assert_eq!(p.geometry.sent_px, [1008, 500]);
        assert!(p.data_url.starts_with("data:image/jpeg;base64,"));
        let c: Crop = "100,0,1000,1000".parse().unwrap();
        let p = prepare_image(&bytes, Some(c)).unwrap();
        assert_eq!(p.geometry.sent_px, [1000, 1000]);
        assert_eq!(p.geometry.original_px_of(50.0, 50.0), [600.0, 500.0]);
        let bad: Crop = "1500,0,1000,10".parse().unwrap();
        assert!(matches!(
            prepare_image(&bytes, Some(bad)),
            Err(ImageError::Refused(_))
        ));
    }

    #[test]
    fn refuses_non_images_and_bombs_before_decoding() {
        assert!(matches!(
            prepare_image(b"GIF89a....", None),
            Err(ImageError::Refused(_))
        ));
        assert!(matches!(
            prepare_image(b"{\"json\": 1}", None),
            Err(ImageError::Refused(_))
        ));
        // A valid PNG header claiming 100000 x 100000 pixels, nothing behind it.
        let mut bomb = png(1, 1);
        bomb[16..20].copy_from_slice(&100_000u32.to_be_bytes());
        bomb[20..24].copy_from_slice(&100_000u32.to_be_bytes());
        let crc = crc32(&bomb[12..29]);
        bomb[29..33].copy_from_slice(&crc.to_be_bytes());
        match prepare_image(&bomb, None) {
            Err(ImageError::Refused(m)) => assert!(m.contains("100000x100000"), "{m}"),
            other => panic!("expected a refusal, got {other:?}"),
        }
        assert!("1,2,3".parse::<Crop>().is_err());
        assert!("1,2,0,4".parse::<Crop>().is_err());
    }

    #[test]
    fn crop_and_downscale_keep_the_right_pixels() {
        let img = image::RgbImage::from_fn(3000, 1000, |x, _| {
            if x < 1500 {
                image::Rgb([255, 0, 0])
            } else {
                image::Rgb([0, 0, 255])
            }
        });
        let mut bytes = Vec::new();
        DynamicImage::ImageRgb8(img)
            .write_to(&mut Cursor::new(&mut bytes), ImageFormat::Png)
            .unwrap();
        let p = prepare_image(&bytes, Some("1500,0,1500,1000".parse().unwrap())).unwrap();
        assert_eq!(p.geometry.sent_px, [1008, 672]);
        let b64 = p.data_url.strip_prefix("data:image/jpeg;base64,").unwrap();
        let jpeg = base64::engine::general_purpose::STANDARD
            .decode(b64)
            .unwrap();
        let back = image::load_from_memory(&jpeg).unwrap().into_rgb8();
        assert_eq!(back.dimensions(), (1008, 672));
        for (x, y) in [(0, 0), (504, 336), (1007, 671)] {
            let px = back.get_pixel(x, y).0;
            assert!(px[2] > 200 && px[0] < 40, "pixel ({x}, {y}) = {px:?}");
        }
    }

    /// CRC-32 (IEEE) as PNG chunks use it.
    fn crc32(data: &[u8]) -> u32 {
        let mut c = 0xFFFF_FFFFu32;
        for &b in data {
            c ^= b as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
            }
        }
        !c
    }

    #[test]
    fn target_size_keeps_aspect() {
        assert_eq!(target_size(1920, 1080), (1008, 567));
        assert_eq!(target_size(1080, 1920), (567, 1008));
        assert_eq!(target_size(800, 600), (800, 600));
        assert_eq!(target_size(100_000, 1), (1008, 1));
    }
}
