//! A camera frame (`6 x H x H`, front RGB on channels 0..3, back RGB on
//! 3..6) as a PNG image.
//!
//! The default layout rebuilds the renderer's `H x 2H` equirectangular
//! panorama (see [`selfi_core::CameraFrame`]): straight ahead in the middle
//! column `H`, the front half on columns `H/2 .. 3H/2`, the back half split
//! over the two edges. [`PanoramaLayout::SideBySide`] instead puts the front
//! half on the left and the back half on the right, as the network sees them.

use std::io::Cursor;
use std::path::Path;

use image::{ImageBuffer, ImageFormat, Rgb, RgbImage};
use selfi_core::CameraFrame;

use super::error::FigureError;
use crate::atomic_write;

const FIGURE: &str = "camera PNG";

/// Column arrangement of the two halves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PanoramaLayout {
    /// The equirectangular panorama, straight ahead in the middle (default).
    #[default]
    Panorama,
    /// Front half | back half.
    SideBySide,
}

/// Options of [`save_camera_png_with`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CameraPngOptions {
    /// Column arrangement (default: [`PanoramaLayout::Panorama`]).
    pub layout: PanoramaLayout,
    /// Integer nearest-neighbour upscaling, for small `H` (default: `1`).
    pub scale: u32,
}

impl Default for CameraPngOptions {
    fn default() -> Self {
        Self {
            layout: PanoramaLayout::Panorama,
            scale: 1,
        }
    }
}

/// The frame as a `2H x H` (times `scale`) RGB image.
pub fn camera_image(
    frame: &CameraFrame,
    options: &CameraPngOptions,
) -> Result<RgbImage, FigureError> {
    let h = frame.size;
    let invalid = |reason: String| FigureError::InvalidInput {
        figure: FIGURE,
        reason,
    };
    if h == 0 {
        return Err(invalid("frame size H is 0".to_owned()));
    }
    if frame.data.len() != CameraFrame::CHANNELS * h * h {
        return Err(invalid(format!(
            "frame of size H = {h} needs 6 * H * H = {} bytes, found {}",
            CameraFrame::CHANNELS * h * h,
            frame.data.len()
        )));
    }
    if options.scale == 0 {
        return Err(invalid("scale must be >= 1".to_owned()));
    }
    let s = options.scale as usize;
    let (w_img, h_img) = (2 * h * s, h * s);
    let (w32, h32) = (
        u32::try_from(w_img).map_err(|_| invalid(format!("image width {w_img} too large")))?,
        u32::try_from(h_img).map_err(|_| invalid(format!("image height {h_img} too large")))?,
    );
    let half_shift = h / 2;
    Ok(ImageBuffer::from_fn(w32, h32, |x, y| {
        let (col, row) = (x as usize / s, y as usize / s);
        // (channel offset, column within the half)
        let (c0, src_col) = match options.layout {
            PanoramaLayout::SideBySide => {
                if col < h {
                    (0, col)
                } else {
                    (3, col - h)
                }
            }
            PanoramaLayout::Panorama => {
                let u = (col + 2 * h - half_shift) % (2 * h);
                if u < h { (0, u) } else { (3, u - h) }
            }
        };
        Rgb([
            frame.get(c0, row, src_col),
            frame.get(c0 + 1, row, src_col),
            frame.get(c0 + 2, row, src_col),
        ])
    }))
}

/// Write the frame as a PNG panorama (default options).
pub fn save_camera_png(frame: &CameraFrame, path: impl AsRef<Path>) -> Result<(), FigureError> {
    save_camera_png_with(frame, path, &CameraPngOptions::default())
}

/// Write the frame as a PNG with the given options.
pub fn save_camera_png_with(
    frame: &CameraFrame,
    path: impl AsRef<Path>,
    options: &CameraPngOptions,
) -> Result<(), FigureError> {
    let path = path.as_ref();
    let img = camera_image(frame, options)?;
    let mut bytes = Cursor::new(Vec::new());
    img.write_to(&mut bytes, ImageFormat::Png)
        .map_err(|source| FigureError::Encode {
            path: path.to_path_buf(),
            source,
        })?;
    atomic_write(path, bytes.get_ref())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::atomic::test_dir::scratch_dir;

    /// Front half pure red, back half pure green; column 0 of the front half bright blue too.
    fn two_tone(h: usize) -> CameraFrame {
        let mut f = CameraFrame::black(h);
        for row in 0..h {
            for col in 0..h {
                f.data[row * h + col] = 255; // front R
                f.data[(4 * h + row) * h + col] = 255; // back G
            }
            f.data[(2 * h + row) * h] = 200; // front B, column 0
        }
        f
    }

    #[test]
    fn panorama_puts_the_front_half_in_the_middle() {
        let h = 8;
        let img = camera_image(&two_tone(h), &CameraPngOptions::default()).unwrap();
        assert_eq!(img.dimensions(), (16, 8));
        // Columns 0..4 and 12..16 show the back half, 4..12 the front half.
        assert_eq!(img.get_pixel(0, 3).0, [0, 255, 0]);
        assert_eq!(img.get_pixel(3, 3).0, [0, 255, 0]);
        assert_eq!(img.get_pixel(4, 3).0, [255, 0, 200]); // front column 0 (azimuth +pi/2)
        assert_eq!(img.get_pixel(8, 3).0, [255, 0, 0]); // straight ahead
        assert_eq!(img.get_pixel(11, 7).0, [255, 0, 0]);
        assert_eq!(img.get_pixel(12, 0).0, [0, 255, 0]);
    }

    #[test]
    fn side_by_side_and_scaled_png_decodes_to_the_right_size() {
        let dir = scratch_dir("fig-camera");
        let path = dir.join("frame.png");
        let opts = CameraPngOptions {
            layout: PanoramaLayout::SideBySide,
            scale: 3,
        };
        save_camera_png_with(&two_tone(8), &path, &opts).unwrap();
        let img = image::open(&path).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (48, 24));
        assert_eq!(img.get_pixel(0, 0).0, [255, 0, 200]);
        assert_eq!(img.get_pixel(23, 23).0, [255, 0, 0]);
        assert_eq!(img.get_pixel(24, 0).0, [0, 255, 0]);

        save_camera_png(&two_tone(8), dir.join("pano.png")).unwrap();
        let img = image::open(dir.join("pano.png")).unwrap();
        assert_eq!((img.width(), img.height()), (16, 8));
    }

    #[test]
    fn wrong_buffer_length_is_refused() {
        let mut f = CameraFrame::black(4);
        f.data.pop();
        let err = camera_image(&f, &CameraPngOptions::default()).unwrap_err();
        assert!(err.to_string().contains("96 bytes, found 95"), "{err}");
    }
}
