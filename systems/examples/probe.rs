use orrery_systems::atmosphere::accuracy::*;
use orrery_systems::atmosphere::*;
fn main() {
    for (name, atm) in [
        ("earth", Atmosphere::earth()),
        ("oneil", Atmosphere::oneil_2004()),
    ] {
        let t0 = std::time::Instant::now();
        let views = standard_views(&atm, 60);
        eprintln!("{name}: reference {:?}", t0.elapsed());
        for layout in [TableLayout::Horizon, TableLayout::Uniform] {
            let table = OpticalDepthTable::with_size(&atm, 256, 256, layout).unwrap();
            for samples in [4, 16, 64] {
                let s = ErrorStats::of(scatter_errors(&atm, &table, samples, &views));
                println!(
                    "{name} {layout:?} {samples}: median {:.4} p99 {:.4} worst {:.4} n {}",
                    s.median, s.p99, s.worst, s.vertices
                );
            }
            for v in &views {
                let s = ErrorStats::of(scatter_errors(&atm, &table, 4, std::slice::from_ref(v)));
                println!(
                    "   {:?} {}: median {:.4} p99 {:.4} n {}",
                    v.place, v.sun_elevation_deg, s.median, s.p99, s.vertices
                );
            }
        }
    }
}
