//! Fuzz the C3D reader and the force-plate computations: no input may panic or allocate more than
//! the file's size warrants. Run with `cargo fuzz run c3d_read` (see fuzz/README.md).
#![no_main]

use comzmp_io::c3d::read_c3d;
use comzmp_io::forceplate::{PlateOptions, net_cop, plate_count, plate_info, plate_signals};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(c) = read_c3d(data, "fuzz.c3d") {
        let mut sig = Vec::new();
        for k in 1..=plate_count(&c).min(64) {
            if let Ok(info) = plate_info(&c, k, "fuzz.c3d") {
                sig.push(plate_signals(&c, &info, &PlateOptions::default()));
            }
        }
        let refs: Vec<_> = sig.iter().collect();
        let _ = net_cop(&refs);
    }
});
