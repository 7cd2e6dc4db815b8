//! The committed fuzz corpus (truncated and corrupted C3D files) and a deterministic in-process
//! mutation run: the reader and the force-plate code must return, never panic, whatever the bytes.

use comzmp_io::c3d::{C3dWriter, Event, WriteAnalog, WritePlate, read_c3d};
use comzmp_io::forceplate::{PlateOptions, net_cop, plate_count, plate_info, plate_signals};
use std::path::PathBuf;

fn corpus_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/corpus/c3d")
}

/// Read and, where that succeeds, compute every plate: the whole path the fuzz target exercises.
fn exercise(bytes: &[u8]) -> bool {
    match read_c3d(bytes, "corpus.c3d") {
        Ok(c) => {
            let mut sig = Vec::new();
            for k in 1..=plate_count(&c).min(64) {
                if let Ok(info) = plate_info(&c, k, "corpus.c3d") {
                    sig.push(plate_signals(&c, &info, &PlateOptions::default()));
                }
            }
            let refs: Vec<_> = sig.iter().collect();
            let _ = net_cop(&refs);
            true
        }
        Err(e) => {
            // Every error names the file.
            assert!(e.to_string().contains("corpus.c3d"), "{e}");
            false
        }
    }
}

/// A small valid file with points, analogs, two plates (TYPE 2 and TYPE 3) and an event.
fn seed() -> Vec<u8> {
    let frames = 6;
    let spf = 2;
    let n = frames * spf;
    let ch = |i: usize| WriteAnalog {
        label: format!("A{i}"),
        description: String::new(),
        unit: if i % 6 >= 3 { "Nmm".into() } else { "N".into() },
        values: (0..n).map(|s| (i * 10 + s) as f64 - 300.0).collect(),
    };
    C3dWriter {
        point_rate_hz: 100.0,
        points: vec![
            ("COM".into(), String::new()),
            ("LHEE".into(), String::new()),
        ],
        positions_m: (0..2 * frames)
            .map(|k| [k as f64 * 0.01, 0.2, 0.9])
            .collect(),
        n_frames: frames,
        analog_per_frame: spf,
        analog: (0..14).map(ch).collect(),
        plates: vec![
            WritePlate {
                kind: 2,
                corners_m: [
                    [0.5, 0.6, 0.0],
                    [0.0, 0.6, 0.0],
                    [0.0, 0.0, 0.0],
                    [0.5, 0.0, 0.0],
                ],
                origin_m: [0.0, 0.0, 0.04],
                channels: vec![1, 2, 3, 4, 5, 6],
                cal_matrix: None,
                cop_poly: None,
            },
            WritePlate {
                kind: 3,
                corners_m: [
                    [1.1, 0.6, 0.0],
                    [0.6, 0.6, 0.0],
                    [0.6, 0.0, 0.0],
                    [1.1, 0.0, 0.0],
                ],
                origin_m: [0.12, 0.2, -0.05],
                channels: (7..=14).collect(),
                cal_matrix: None,
                cop_poly: None,
            },
        ],
        events: vec![Event {
            label: "Release".into(),
            context: "General".into(),
            time_s: 0.01,
        }],
        software: String::new(),
        zero_frames: [1, 2],
        first_frame: 1,
    }
    .to_bytes()
    .expect("seed")
}

/// Replace the one-value int parameter `name` of group `gid` by a float one holding `value`. The record
/// grows by 2 bytes: its relative `next` offset grows by 2 and 2 bytes of the parameter section's zero
/// padding (just before the data) are dropped.
fn int_param_to_float(s: &[u8], name: &[u8], gid: u8, value: f32) -> Option<Vec<u8>> {
    let mut key = vec![name.len() as u8, gid];
    key.extend_from_slice(name);
    let pos = s.windows(key.len()).position(|w| w == key.as_slice())? + 2;
    let mut b = s.to_vec();
    let next_at = pos + name.len();
    let next = u16::from_le_bytes([b[next_at], b[next_at + 1]]) + 2;
    b[next_at..next_at + 2].copy_from_slice(&next.to_le_bytes());
    let data = next_at + 2;
    let mut rec = vec![4u8, 0];
    rec.extend(value.to_le_bytes());
    rec.push(0);
    b.splice(data..data + 5, rec);
    let data_start = (u16::from_le_bytes([b[16], b[17]]) as usize - 1) * 512;
    b.drain(data_start..data_start + 2);
    Some(b)
}

/// The corrupted variants committed to the corpus, by name.
fn variants() -> Vec<(String, Vec<u8>)> {
    let s = seed();
    let mut v = vec![("seed.c3d".to_string(), s.clone())];
    for cut in [
        0usize,
        1,
        2,
        100,
        511,
        512,
        515,
        700,
        1024,
        s.len() - 513,
        s.len() - 1,
    ] {
        v.push((
            format!("truncated-{cut}.c3d"),
            s[..cut.min(s.len())].to_vec(),
        ));
    }
    let mut set = |name: &str, at: usize, bytes: &[u8]| {
        let mut b = s.clone();
        b[at..at + bytes.len()].copy_from_slice(bytes);
        v.push((name.to_string(), b));
    };
    set("header-frames-65535.c3d", 8, &65535u16.to_le_bytes());
    set("header-points-65535.c3d", 2, &65535u16.to_le_bytes());
    set("header-analog-65535.c3d", 4, &65535u16.to_le_bytes());
    set("header-param-block-0.c3d", 0, &[0]);
    set("header-param-block-255.c3d", 0, &[255]);
    set("header-data-start-0.c3d", 16, &0u16.to_le_bytes());
    set("header-data-start-65535.c3d", 16, &65535u16.to_le_bytes());
    set("processor-99.c3d", 512 + 3, &[99]);
    set("param-offset-0.c3d", 512 + 4 + 2 + 5, &0u16.to_le_bytes());
    set(
        "param-offset-max.c3d",
        512 + 4 + 2 + 5,
        &65535u16.to_le_bytes(),
    );
    set("param-name-length-127.c3d", 512 + 4, &[127]);
    // Count parameters turned into floats with absurd values: must be refused or capped, never
    // allocated or looped over (a float EVENT:USED of 1e30 once made the reader spin).
    for (name, group, value) in [
        (
            "point-frames-2pow31.c3d",
            (b"FRAMES".as_slice(), 1u8),
            2f32.powi(31),
        ),
        ("event-used-1e30.c3d", (b"USED".as_slice(), 5u8), 1e30),
        ("plates-used-1e30.c3d", (b"USED".as_slice(), 3u8), 1e30),
        (
            "analog-used-minus-1e30.c3d",
            (b"USED".as_slice(), 2u8),
            -1e30,
        ),
    ] {
        if let Some(b) = int_param_to_float(&s, group.0, group.1, value) {
            v.push((name.into(), b));
        }
    }
    v
}

#[test]
fn committed_corpus_never_panics() {
    let dir = corpus_dir();
    let mut n = 0;
    for e in std::fs::read_dir(&dir).expect("corpus folder") {
        let p = e.expect("entry").path();
        let bytes = std::fs::read(&p).expect("read");
        exercise(&bytes);
        n += 1;
    }
    assert!(n >= 20, "corpus has only {n} files");
}

#[test]
fn corpus_matches_its_generator() {
    // The committed files are exactly what `variants()` makes, so the corpus stays reproducible.
    for (name, bytes) in variants() {
        let p = corpus_dir().join(&name);
        let on_disk = std::fs::read(&p).unwrap_or_else(|_| {
            panic!(
                "{} missing: run the ignored test regenerate_corpus",
                p.display()
            )
        });
        assert_eq!(on_disk, bytes, "{name}");
    }
}

#[test]
fn huge_claims_are_refused_without_allocating() {
    for (name, bytes) in variants() {
        if name.starts_with("point-frames-2pow31") || name.starts_with("header-frames") {
            let e = read_c3d(&bytes, "corpus.c3d").expect_err(&name).to_string();
            assert!(e.contains("truncated"), "{name}: {e}");
        }
        if name.starts_with("event-used") || name.starts_with("plates-used") {
            // Readable: the claims are capped by what the file holds.
            let c = read_c3d(&bytes, "corpus.c3d").expect(&name);
            assert!(c.events.len() <= 1, "{name}");
            assert!(plate_count(&c) <= 2, "{name}");
        }
    }
    assert!(exercise(&seed()));
}

#[test]
fn deterministic_mutations_never_panic() {
    let s = seed();
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let mut ok = 0;
    for _ in 0..4000 {
        let mut b = s.clone();
        match next() % 4 {
            0 => {
                let at = (next() as usize) % b.len();
                b[at] = next() as u8;
            }
            1 => {
                for _ in 0..8 {
                    let at = (next() as usize) % b.len();
                    b[at] ^= 1 << (next() % 8);
                }
            }
            2 => {
                let cut = (next() as usize) % b.len();
                b.truncate(cut);
            }
            _ => {
                // A header or parameter 16-bit field set to an extreme.
                let at = (next() as usize) % 1024.min(b.len() - 1);
                let v = [0u16, 1, 255, 32767, 32768, 65535][(next() % 6) as usize];
                b[at..at + 2].copy_from_slice(&v.to_le_bytes());
            }
        }
        if exercise(&b) {
            ok += 1;
        }
    }
    // Some mutations leave a readable file: the run exercised the plate code, not only the errors.
    assert!(ok > 100, "only {ok} mutated files were readable");
}

#[test]
#[ignore = "writes the corpus files; run once after changing variants()"]
fn regenerate_corpus() {
    let dir = corpus_dir();
    std::fs::create_dir_all(&dir).expect("mkdir");
    for (name, bytes) in variants() {
        std::fs::write(dir.join(name), bytes).expect("write");
    }
}
