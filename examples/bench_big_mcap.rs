//! The large-MCAP read benchmark (not a test): writes a big MCAP log and
//! reads it back with `read_log`, printing the throughput. Run in release,
//! under `/usr/bin/time -v` for the peak resident memory:
//!
//! ```text
//! cargo run --release --example bench_big_mcap -- generate FILE [MB] [BLOB_KB]
//! cargo run --release --example bench_big_mcap -- read FILE
//! ```
//!
//! `generate`: about MB megabytes (default 1000) of sensor JSON messages,
//! zstd-compressed: IMU at 100 Hz, wheels and steering at 50 Hz, GPS at
//! 10 Hz; with BLOB_KB > 0 also a 10 Hz `/camera` channel of that many KiB
//! of random (incompressible) bytes, which the reader must skip.
//! `bench/big_mcap.sh` runs both.
use std::collections::BTreeMap;
use std::path::Path;
use std::process::ExitCode;

use mcap::records::MessageHeader;
use rand::{Rng, SeedableRng};
use rcv_est::io::mcap::read_log;
use rcv_est::io::ReadOptions;

fn generate(path: &Path, target_bytes: u64, blob_kb: usize) -> Result<(), String> {
    let err = |e: mcap::McapError| format!("{}: {e}", path.display());
    let file = std::fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut w = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .create(std::io::BufWriter::new(file))
        .map_err(err)?;
    let none = BTreeMap::new();
    let mut ch = BTreeMap::new();
    for t in ["/imu", "/wheels", "/steering", "/gps", "/camera"] {
        let s = w.add_schema(t, "jsonschema", b"{}").map_err(err)?;
        let enc = if t == "/camera" { "raw" } else { "json" };
        ch.insert(t, w.add_channel(s, t, enc, &none).map_err(err)?);
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut blob = vec![0u8; blob_kb * 1024];
    let mut written: u64 = 0;
    let mut i: u64 = 0;
    while written < target_bytes {
        // Time, s: 100 Hz steps from 1000 s.
        let t = 1000.0 + i as f64 * 0.01;
        let ns = (t * 1e9) as u64;
        let mut put = |topic: &str, data: &[u8], written: &mut u64| -> Result<(), String> {
            w.write_to_known_channel(
                &MessageHeader {
                    channel_id: ch[topic],
                    sequence: i as u32,
                    log_time: ns,
                    publish_time: ns,
                },
                data,
            )
            .map_err(err)?;
            // 31 bytes: a message record's header.
            *written += data.len() as u64 + 31;
            Ok(())
        };
        let mut r = || rng.random_range(-10.0..10.0f64);
        let imu = format!(
            r#"{{"t":{t},"ax":{},"ay":{},"az":{},"gx":{},"gy":{},"gz":{}}}"#,
            r(),
            r(),
            r(),
            r(),
            r(),
            r()
        );
        put("/imu", imu.as_bytes(), &mut written)?;
        if i % 2 == 0 {
            let wh = format!(
                r#"{{"t":{t},"v_fl":{},"v_fr":{},"v_rl":{},"v_rr":{}}}"#,
                r(),
                r(),
                r(),
                r()
            );
            put("/wheels", wh.as_bytes(), &mut written)?;
            let st = format!(r#"{{"t":{t},"sw":{}}}"#, r());
            put("/steering", st.as_bytes(), &mut written)?;
        }
        if i % 10 == 0 {
            let g = format!(
                r#"{{"t":{t},"lat":{},"lon":{},"alt":{}}}"#,
                59.0 + r() * 1e-3,
                17.0 + r() * 1e-3,
                r()
            );
            put("/gps", g.as_bytes(), &mut written)?;
            if blob_kb > 0 {
                rng.fill(&mut blob[..]);
                put("/camera", &blob, &mut written)?;
            }
        }
        i += 1;
    }
    w.finish().map_err(err)?;
    Ok(())
}

fn read(path: &Path) -> Result<(), String> {
    let size = std::fs::metadata(path)
        .map_err(|e| format!("{}: {e}", path.display()))?
        .len() as f64;
    let start = std::time::Instant::now();
    let log = read_log(path, &ReadOptions::default()).map_err(|e| e.to_string())?;
    let s = start.elapsed().as_secs_f64();
    let n: usize = log.sample_counts().values().sum();
    println!(
        "BENCH {}: {:.0} MB in {s:.2} s = {:.0} MB/s; {n} samples decoded = {:.2} M samples/s",
        path.display(),
        size / 1e6,
        size / 1e6 / s,
        n as f64 / s / 1e6
    );
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let num = |k: usize, d: u64| -> Result<u64, String> {
        args.get(k).map_or(Ok(d), |v| {
            v.parse()
                .map_err(|_| format!("`{v}` is not a whole number"))
        })
    };
    let result = match args.first().map(String::as_str) {
        Some("generate") if args.len() >= 2 => (|| {
            let mb = num(2, 1000)?;
            let blob_kb = num(3, 0)? as usize;
            generate(Path::new(&args[1]), mb * 1_000_000, blob_kb)
        })(),
        Some("read") if args.len() == 2 => read(Path::new(&args[1])),
        _ => Err("usage: bench_big_mcap generate FILE [MB] [BLOB_KB] | read FILE".into()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("bench_big_mcap: {e}");
            ExitCode::FAILURE
        }
    }
}
