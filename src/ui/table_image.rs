//! The optical-depth table as a picture a person can inspect: the four
//! channels side by side in grey, in the table's own texel order (height
//! across, ground at left; angle from vertical down, 0 degrees at top).

use std::{fs, io, path::Path};

use orrery_systems::atmosphere::{Atmosphere, OpticalDepthTable};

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
