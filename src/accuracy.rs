//! `orrery accuracy`: how far per-vertex scattering is from the brute-force
//! reference, for every preset, layout and a range of sample counts.

use std::error::Error;
use std::io::Write;

use orrery_systems::atmosphere::OpticalDepthTable;
use orrery_systems::atmosphere::accuracy::{ErrorStats, scatter_errors, standard_views};

use crate::cli::{LAYOUTS, Preset, layout_name};

/// From the fewest samples a vertex shader might take to well past where
/// the table, not the sample count, limits the error.
pub const SAMPLE_COUNTS: [u32; 5] = [3, 4, 8, 16, 64];

pub const HEADER: &str = "| atmosphere | layout | samples | median | 99th percentile | worst | vertices |\n\
                          | --- | --- | ---: | ---: | ---: | ---: | ---: |";

/// Writes the Markdown table to `out`, a row at a time, so that a slow run
/// shows progress.
pub fn report(directions: usize, out: &mut impl Write) -> Result<(), Box<dyn Error>> {
    writeln!(out, "{HEADER}")?;
    for preset in Preset::ALL {
        let atmosphere = preset.atmosphere();
        // The reference is by far the slowest part, and the same for every row.
        let views = standard_views(&atmosphere, directions);
        for layout in LAYOUTS {
            let table = OpticalDepthTable::with_size(
                &atmosphere,
                OpticalDepthTable::DEFAULT_WIDTH,
                OpticalDepthTable::DEFAULT_HEIGHT,
                layout,
            )?;
            for samples in SAMPLE_COUNTS {
                let stats = ErrorStats::of(scatter_errors(&atmosphere, &table, samples, &views));
                writeln!(
                    out,
                    "{}",
                    row(preset.name(), layout_name(layout), samples, &stats)
                )?;
                out.flush()?;
            }
        }
    }
    Ok(())
}

fn row(atmosphere: &str, layout: &str, samples: u32, stats: &ErrorStats) -> String {
    let percent = |fraction: f32| format!("{:.2}%", fraction * 100.0);
    format!(
        "| {atmosphere} | {layout} | {samples} | {} | {} | {} | {} |",
        percent(stats.median),
        percent(stats.p99),
        percent(stats.worst),
        stats.vertices
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn row_shows_percentages_with_two_decimals() {
        let stats = ErrorStats {
            median: 0.001234,
            p99: 0.0456,
            worst: 1.5,
            vertices: 900,
        };
        assert_eq!(
            row("earth", "horizon", 8, &stats),
            "| earth | horizon | 8 | 0.12% | 4.56% | 150.00% | 900 |"
        );
    }

    #[test]
    fn header_and_rows_have_the_same_columns() {
        let stats = ErrorStats::of(vec![0.0]);
        let cells = |line: &str| line.matches('|').count();
        let row = row("earth", "uniform", 3, &stats);
        for line in HEADER.lines() {
            assert_eq!(cells(line), cells(&row), "{line}");
        }
    }
}
