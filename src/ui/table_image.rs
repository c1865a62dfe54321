//! A body's lookup tables as pictures a person can inspect, in each
//! table's own texel order: the optical-depth table's four channels side
//! by side in grey (height across, ground at left; angle from vertical
//! down, 0 degrees at top), and the multiple-scattering table's radiance
//! in colour beside its irradiance in grey (height across; the light's
//! zenith cosine down).

use std::{fs, io, path::Path};

use orrery_systems::atmosphere::{Atmosphere, MultipleScatteringTable, OpticalDepthTable};

/// Black columns between panels, so that one channel's edge cannot be
/// mistaken for the next one's.
pub const GAP: usize = 4;

/// An 8-bit greyscale image, row-major, one byte a pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct GreyImage {
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<u8>,
}

/// An 8-bit RGB image, row-major, three bytes a pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct RgbImage {
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<u8>,
}

/// Channels 0 | 1 | 2 | 3 of `table`, each `table.width()` by
/// `table.height()` pixels, with [`GAP`] black columns between them.
///
/// Densities (channels 0 and 2) lie in [0, 1] and are written linearly.
/// Optical lengths (1 and 3) span many orders of magnitude between the
/// zenith and the horizon, so a linear map would show only the rays through
/// the planet; each is shown as `ln(1 + length / scale_height)` over that
/// channel's largest such value, which keeps the zenith rays (about one
/// scale height) visibly apart from black.
pub fn channel_strip(table: &OpticalDepthTable, atmosphere: &Atmosphere) -> GreyImage {
    let (columns, rows) = (table.width(), table.height());
    let channel = |c: usize| table.texels().iter().skip(c).step_by(4).copied();
    let panels = [
        channel(0).map(to_byte).collect(),
        log_scaled(channel(1), atmosphere.rayleigh_scale_height),
        channel(2).map(to_byte).collect(),
        log_scaled(channel(3), atmosphere.mie_scale_height),
    ];
    let width = 4 * columns + 3 * GAP;
    let mut pixels = vec![0; width * rows];
    for (c, panel) in panels.iter().enumerate() {
        let left = c * (columns + GAP);
        for (row, texels) in panel.chunks_exact(columns).enumerate() {
            pixels[row * width + left..][..columns].copy_from_slice(texels);
        }
    }
    GreyImage {
        width,
        height: rows,
        pixels,
    }
}

/// How far below a panel's largest value the multiple-scattering picture's
/// log scale reaches before it turns linear toward black: four decades,
/// which take in twilight, where the sky's light falls by orders of
/// magnitude.
const MULTIPLE_FLOOR: f32 = 1e-4;

/// The mean radiance of the higher orders (RGB) | the luminance of the
/// sky's irradiance on a horizontal surface (grey), each `ms.width()` by
/// `ms.height()` pixels, with [`GAP`] black columns between them. Columns
/// are heights as `sqrt(h / thickness)`, ground at left; rows the cosine
/// of the light's zenith angle from -1 (the light straight below) at top
/// to 1 (overhead) at bottom, crowded round the horizon.
///
/// Both span orders of magnitude between noon and deep twilight, so each
/// panel is shown as the optical lengths are, `ln(1 + value / s)` over its
/// largest such value, with `s` the panel's largest value times
/// [`MULTIPLE_FLOOR`]; the three colours share one scale, so that the hue
/// says which colour dominates.
pub fn multiple_scattering_strip(ms: &MultipleScatteringTable) -> RgbImage {
    let (columns, rows) = (ms.width(), ms.height());
    let texels = ms.texels();
    let radiance = relative_log(texels.chunks_exact(4).flat_map(|t| [t[0], t[1], t[2]]));
    let irradiance = relative_log(texels.chunks_exact(4).map(|t| t[3]));
    let width = 2 * columns + GAP;
    let mut pixels = vec![0; 3 * width * rows];
    for (row, out) in pixels.chunks_exact_mut(3 * width).enumerate() {
        out[..3 * columns].copy_from_slice(&radiance[3 * row * columns..][..3 * columns]);
        let greys = &irradiance[row * columns..][..columns];
        for (pixel, &grey) in out[3 * (columns + GAP)..].chunks_exact_mut(3).zip(greys) {
            pixel.fill(grey);
        }
    }
    RgbImage {
        width,
        height: rows,
        pixels,
    }
}

/// [`log_scaled`] with a scale of [`MULTIPLE_FLOOR`] times the largest of
/// `values`; all black when none is above zero.
fn relative_log(values: impl Iterator<Item = f32>) -> Vec<u8> {
    let values: Vec<f32> = values.collect();
    let max = values.iter().copied().fold(0.0, f32::max);
    if max > 0.0 && max.is_finite() {
        log_scaled(values.into_iter(), max * MULTIPLE_FLOOR)
    } else {
        vec![0; values.len()]
    }
}

fn log_scaled(lengths: impl Iterator<Item = f32>, scale_height: f32) -> Vec<u8> {
    let logs: Vec<f32> = lengths
        .map(|length| (length.max(0.0) / scale_height).ln_1p())
        .collect();
    let max = logs.iter().copied().fold(0.0, f32::max);
    if max > 0.0 {
        logs.iter().map(|&l| to_byte(l / max)).collect()
    } else {
        vec![0; logs.len()]
    }
}

fn to_byte(unit: f32) -> u8 {
    // The cast saturates, and sends NaN to 0.
    (unit.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// Writes `image` to `path` as an 8-bit greyscale PNG.
pub fn write_png(image: &GreyImage, path: &Path) -> io::Result<()> {
    let side = |n: usize| u32::try_from(n).map_err(io::Error::other);
    // Encoding to memory first means a failed write leaves no half-written
    // image open behind a buffer whose flush error would go unseen.
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, side(image.width)?, side(image.height)?);
    encoder.set_color(png::ColorType::Grayscale);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(&image.pixels)?;
    writer.finish()?;
    fs::write(path, bytes)
}

#[cfg(test)]
mod tests {
    use orrery_systems::atmosphere::TableLayout;

    use super::*;

    fn strip(columns: usize, rows: usize) -> (OpticalDepthTable, GreyImage) {
        let atmosphere = Atmosphere::earth();
        let table =
            OpticalDepthTable::with_size(&atmosphere, columns, rows, TableLayout::Horizon).unwrap();
        let image = channel_strip(&table, &atmosphere);
        (table, image)
    }

    #[test]
    fn panels_sit_side_by_side_with_black_gaps() {
        let (table, image) = strip(6, 4);
        assert_eq!((image.width, image.height), (4 * 6 + 3 * GAP, 4));
        assert_eq!(image.pixels.len(), image.width * image.height);
        for row in 0..4 {
            for gap in 0..3 {
                let left = 6 + gap * (6 + GAP);
                let pixels = &image.pixels[row * image.width + left..][..GAP];
                assert_eq!(pixels, [0; GAP], "row {row}, gap {gap}");
            }
            for column in 0..6 {
                let density = table.texel(column, row)[0];
                assert_eq!(
                    image.pixels[row * image.width + column],
                    to_byte(density),
                    "column {column}, row {row}"
                );
            }
        }
    }

    #[test]
    fn lengths_fill_the_grey_range() {
        let (_, image) = strip(8, 8);
        for panel in [1, 3] {
            let left = panel * (8 + GAP);
            let values: Vec<u8> = (0..8)
                .flat_map(|row| image.pixels[row * image.width + left..][..8].to_vec())
                .collect();
            assert_eq!(values.iter().max(), Some(&255), "panel {panel}");
            // The zenith ray from the ground crosses about one scale height:
            // ln 2 against the horizon's ln(1 + thousands), dim but not black.
            let zenith = values[0];
            assert!((1..128).contains(&zenith), "panel {panel}: {zenith}");
        }
    }

    #[test]
    fn log_scale_is_relative_to_the_largest() {
        let scale = 100.0;
        let max = (1.0f32 + 1e6 / scale).ln();
        assert_eq!(
            log_scaled([0.0, scale, 1e6, -5.0, f32::NAN].into_iter(), scale),
            [0, to_byte(2f32.ln() / max), 255, 0, 0]
        );
        assert_eq!(log_scaled([0.0, 0.0].into_iter(), scale), [0, 0]);
    }

    #[test]
    fn the_multiple_scattering_strip_shows_radiance_beside_irradiance() {
        let ms =
            MultipleScatteringTable::new(&Atmosphere::earth(), glam::Vec3::splat(0.3)).unwrap();
        let image = multiple_scattering_strip(&ms);
        let (columns, rows) = (ms.width(), ms.height());
        assert_eq!((image.width, image.height), (2 * columns + GAP, rows));
        assert_eq!(image.pixels.len(), 3 * image.width * image.height);
        let pixel = |x: usize, y: usize| &image.pixels[3 * (y * image.width + x)..][..3];
        let texel = |x: usize, y: usize| &ms.texels()[4 * (y * columns + x)..][..4];
        for y in 0..rows {
            for x in columns..columns + GAP {
                assert_eq!(pixel(x, y), [0; 3], "gap at {x},{y}");
            }
        }
        // Each panel's brightest texel is white, in its own channel; the
        // irradiance panel is grey.
        let brightest = |value: &dyn Fn(&[f32]) -> f32| {
            (0..rows)
                .flat_map(|y| (0..columns).map(move |x| (x, y)))
                .max_by(|&a, &b| value(texel(a.0, a.1)).total_cmp(&value(texel(b.0, b.1))))
                .unwrap()
        };
        let (x, y) = brightest(&|t| t[3]);
        assert_eq!(pixel(columns + GAP + x, y), [255; 3]);
        let (x, y) = brightest(&|t| t[2]);
        assert_eq!(pixel(x, y)[2], 255);
        // One scale for all three colours and for every texel: brighter is
        // never darker on screen, across texels and across colours.
        for y in 0..rows {
            for x in 0..columns {
                let (t, p) = (texel(x, y), pixel(x, y));
                for (a, b) in [(0, 1), (1, 2), (0, 2)] {
                    if t[a] >= t[b] {
                        assert!(p[a] >= p[b], "{x},{y}: {t:?} shown as {p:?}");
                    }
                }
                if x + 1 < columns && texel(x + 1, y)[3] >= t[3] {
                    let g = pixel(columns + GAP + x, y)[0];
                    assert!(pixel(columns + GAP + x + 1, y)[0] >= g, "{x},{y}");
                }
            }
        }
        // With the light overhead (the bottom row) the Earth's sky is blue
        // and bright on the ground; with it straight below (the top row)
        // it is four decades and more below that, near black.
        let noon = pixel(0, rows - 1);
        assert!(noon[2] > noon[0], "{noon:?}");
        assert!(pixel(columns + GAP, rows - 1)[0] > 200);
        assert!(pixel(0, 0).iter().all(|&c| c < 40), "{:?}", pixel(0, 0));
    }

    #[test]
    fn png_round_trips() {
        let image = GreyImage {
            width: 3,
            height: 2,
            pixels: vec![0, 1, 2, 253, 254, 255],
        };
        let path =
            std::env::temp_dir().join(format!("orrery-round-trip-{}.png", std::process::id()));
        write_png(&image, &path).unwrap();
        let file = io::BufReader::new(fs::File::open(&path).unwrap());
        let mut reader = png::Decoder::new(file).read_info().unwrap();
        let mut pixels = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut pixels).unwrap();
        fs::remove_file(&path).unwrap();
        assert_eq!((info.width, info.height), (3, 2));
        assert_eq!(info.color_type, png::ColorType::Grayscale);
        assert_eq!(pixels, image.pixels);
    }
}
