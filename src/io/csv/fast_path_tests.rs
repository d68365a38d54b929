//! The fast record path ([`Records`]) against the csv crate's reader it
//! replaced ([`CsvRecords`]): same samples, same skipped rows, same error
//! texts, whole-file and streamed, on generated CSV texts.

use super::*;
use proptest::prelude::*;

/// A reader giving at most `first` bytes on the first read and `k`
/// afterwards, so that records and the header straddle buffer refills.
/// `first` must exceed 3: csv-core strips a BOM only when its first
/// input holds more than the BOM (a file's first read does).
struct Chunked {
    data: Vec<u8>,
    at: usize,
    first: usize,
    k: usize,
}

impl Read for Chunked {
    fn read(&mut self, out: &mut [u8]) -> std::io::Result<usize> {
        let max = if self.at == 0 { self.first } else { self.k };
        let n = max.min(out.len()).min(self.data.len() - self.at);
        out[..n].copy_from_slice(&self.data[self.at..self.at + n]);
        self.at += n;
        Ok(n)
    }
}

/// How a test opens a CSV text.
#[derive(Debug, Clone, Copy)]
enum Open {
    /// The csv crate reads the records (the reference).
    Reference,
    /// The fast path, the text given in reads of (first, k) bytes.
    Fast(usize, usize),
}

fn input(text: &[u8], how: Open, stream: &'static str) -> Result<CsvInput> {
    let path = Path::new("log/x.csv");
    let size = text.len() as u64;
    match how {
        Open::Reference => CsvInput::from_reader_csv_crate(
            Box::new(std::io::Cursor::new(text.to_vec())),
            size,
            path,
            stream,
        ),
        Open::Fast(first, k) => CsvInput::from_reader(
            Box::new(Chunked {
                data: text.to_vec(),
                at: 0,
                first,
                k,
            }),
            size,
            path,
            stream,
        ),
    }
}

fn show<T: std::fmt::Debug>(r: Result<Rows<T>>) -> String {
    match r {
        Ok(r) => format!("ok {:?} bad {} first {:?}", r.items, r.bad, r.first_bad),
        Err(e) => format!("error {e}"),
    }
}

/// Everything the whole-file reader of `stream` gives for `text`.
fn whole(stream: &'static str, text: &[u8], how: Open, skip: bool) -> String {
    let m = Mapping::default();
    let mut w = Vec::new();
    let r = (|| -> Result<String> {
        let inp = input(text, how, stream)?;
        Ok(match stream {
            stream::IMU => show(read_imu::<ImuSample>(inp, &m, skip)),
            stream::WHEELS => match read_wheels(inp, &m, skip, &mut w) {
                Ok((u, r)) => format!("{u:?} {}", show(Ok(r))),
                Err(e) => show::<()>(Err(e)),
            },
            stream::STEERING => show(read_steering(inp, &m, skip, &mut w)),
            stream::GPS => show(read_gps(inp, &m, skip)),
            stream::ROAD => show(read_road(inp, &m, skip)),
            _ => show(read_truth(inp, &m, skip)),
        })
    })();
    match r {
        Ok(s) => format!("{s} warnings {w:?}"),
        Err(e) => format!("error {e}"),
    }
}

fn drain<T: Copy + std::fmt::Debug>(mut s: CsvStream<T>) -> String {
    let mut out = String::new();
    loop {
        match s.next() {
            Ok(Some(v)) => {
                let _ = write!(out, "{v:?};");
            }
            Ok(None) => break,
            Err(e) => {
                let _ = write!(out, "error {e}");
                break;
            }
        }
    }
    let _ = write!(
        out,
        " bad {} dup {} count {} {:?}",
        s.bad(),
        s.duplicates(),
        s.count(),
        s.bad_row_warning("x.csv")
    );
    out
}

/// Everything the streaming reader of `stream` gives for `text`.
fn streamed(stream: &'static str, text: &[u8], how: Open, skip: bool) -> String {
    let m = Mapping::default();
    let mut w = Vec::new();
    let r = (|| -> Result<String> {
        let inp = input(text, how, stream)?;
        Ok(match stream {
            stream::IMU => {
                let p = imu_parser(&inp, &m)?;
                drain(CsvStream::new(inp, Box::new(p), |s| s.t, skip))
            }
            stream::WHEELS => {
                let (u, p) = wheels_parser(&inp, &m, &mut w)?;
                format!("{u:?} {}", drain(CsvStream::new(inp, p, |s| s.t, skip)))
            }
            stream::STEERING => {
                let p = steering_parser(&inp, &m, &mut w)?;
                drain(CsvStream::new(inp, p, |s| s.t, skip))
            }
            stream::GPS => {
                let p = gps_parser(&inp, &m)?;
                drain(CsvStream::new(inp, Box::new(p), |s| s.t, skip))
            }
            stream::ROAD => {
                let p = road_parser(&inp, &m)?;
                drain(CsvStream::new(inp, Box::new(p), |s| s.t, skip))
            }
            _ => {
                let p = truth_parser(&inp, &m)?;
                drain(CsvStream::new(inp, Box::new(p), |s| s.t, skip))
            }
        })
    })();
    match r {
        Ok(s) => format!("{s} warnings {w:?}"),
        Err(e) => format!("error {e}"),
    }
}

/// (stream, required columns, optional and unknown columns).
const STREAMS: [(&str, &[&str], &[&str]); 6] = [
    (
        stream::IMU,
        &["t", "ay", "gz"],
        &["ax", "az", "gx", "gy", "AX", "gz_deg", "extra"],
    ),
    (
        stream::WHEELS,
        &["t", "w_fl", "w_fr", "w_rl", "w_rr"],
        &["v_fl", "v_fr", "v_rl", "v_rr", "x"],
    ),
    (
        stream::STEERING,
        &["t"],
        &["d_fl", "d_fr", "d_rl", "d_rr", "sw", "sw_deg", "note"],
    ),
    (
        stream::GPS,
        &["t", "lat", "lon"],
        &["alt", "course", "speed", "hacc", "lat_rad", "sats"],
    ),
    (stream::ROAD, &["t", "bank", "slope"], &["q"]),
    (
        stream::TRUTH,
        &["t", "lat", "lon"],
        &["alt", "vx", "vy", "yaw", "yaw_rate", "z"],
    ),
];

/// A cell: numbers in many spellings, and (weight `odd` against 70)
/// what csv and the parser treat specially.
fn cell(odd: u32) -> impl Strategy<Value = String> {
    prop_oneof![
        60 => (-99_999i64..99_999, 0usize..7).prop_map(|(v, d)| {
            let s = format!("{:.*}", d, v as f64 / 10f64.powi(d as i32));
            s
        }),
        10 => (0u64..u64::MAX, 0usize..25).prop_map(|(v, d)| format!("{v}.{:0>d$}", 7)),
        odd => prop::sample::select(vec![
            "", " ", "  1.5 ", "\t2", "1e3", "-2.5E-2", ".5", "5.", "-.25", "+7", "-0",
            "0.1000000000000000055511151231257827", "abc", "NaN", "inf", "-inf", "1.2.3",
            "0x10", "\"1.5\"", "\"1,5\"", "\"2\n\"", "\"\"", "\" 4 \"", "\"3\"\"\"",
            "1\"2", "\"a\"b", "\u{feff}1", "#5", "1#", "95", "-200", "200", "-1", "\u{e9}",
            "\"\r\n7\"", "\"#\"", "1,",
        ])
        .prop_map(String::from),
    ]
}

/// What may come before a line: nothing, comments, empty lines.
fn before() -> impl Strategy<Value = &'static str> {
    prop::sample::select(vec![
        "",
        "",
        "",
        "",
        "",
        "# c\n",
        "#\"x,\"y\r\n",
        "\n",
        "\r\n",
        "\r",
        "#\n",
        "  \n",
        "#",
    ])
}

fn eol() -> impl Strategy<Value = &'static str> {
    prop::sample::select(vec!["\n", "\n", "\n", "\n", "\r\n", "\r", "\n\r"])
}

/// A CSV text for stream `STREAMS[which]`; `odd` weighs odd cells (see [`cell`]).
fn text(which: usize, odd: u32) -> impl Strategy<Value = String> {
    let (_, req, opt) = STREAMS[which];
    let header = (
        prop::sample::subsequence(opt.to_vec(), 0..=opt.len()),
        0u8..10,
    )
        .prop_flat_map(move |(extra, drop)| {
            let mut names: Vec<&str> = req.to_vec();
            if drop == 0 {
                names.remove(names.len() - 1);
            }
            names.extend(extra);
            Just(names).prop_shuffle()
        });
    (
        header,
        prop::collection::vec(any::<u8>(), 16),
        prop::collection::vec(
            (
                prop::collection::vec(cell(odd), 12),
                0u8..40,
                before(),
                eol(),
                0usize..4,
            ),
            0..14,
        ),
        before(),
        eol(),
        any::<bool>(),
        any::<bool>(),
    )
        .prop_map(move |(names, pads, rows, pre, heol, bom, last_eol)| {
            let mut s = String::new();
            if bom {
                s.push('\u{feff}');
            }
            s.push_str(pre);
            let cells: Vec<String> = names
                .iter()
                .zip(&pads)
                .map(|(n, p)| match p % 8 {
                    0 => format!(" {n} "),
                    1 => n.to_uppercase(),
                    2 => format!("\"{n}\""),
                    _ => n.to_string(),
                })
                .collect();
            s.push_str(&cells.join(","));
            s.push_str(heol);
            let ti = names.iter().position(|n| *n == "t");
            let nrows = rows.len();
            for (i, (mut cells, fault, pre, eol, tsp)) in rows.into_iter().enumerate() {
                cells.truncate(names.len());
                if let Some(ti) = ti {
                    let t = if fault == 2 { i as f64 - 3.0 } else { i as f64 };
                    cells[ti] = match (fault, tsp) {
                        (3, _) => cells[ti].clone(),
                        (4, _) if i > 0 => format!("{}", i - 1),
                        (_, 0) => format!("{t}"),
                        (_, 1) => format!("{:.6}", t / 100.0),
                        (_, 2) => format!(" {:.3} ", t * 0.01),
                        _ => format!("{:e}", t * 0.01),
                    };
                }
                match fault {
                    0 => {
                        cells.pop();
                    }
                    1 => cells.push("1".into()),
                    _ => {}
                }
                s.push_str(pre);
                s.push_str(&cells.join(","));
                if i + 1 < nrows || last_eol {
                    s.push_str(eol);
                }
            }
            s
        })
}

/// A stream, its text, and the read sizes of [`Open::Fast`].
fn case() -> impl Strategy<Value = (usize, String, usize, usize)> {
    (0..STREAMS.len(), prop::sample::select(vec![1u32, 30]))
        .prop_flat_map(|(w, odd)| (Just(w), text(w, odd), 1usize..80, 1usize..12))
}

/// The texts of a log directory (imu, wheels, steering, maybe gps).
fn log_texts() -> impl Strategy<Value = Vec<(&'static str, String)>> {
    let odd = prop::sample::select(vec![1u32, 30]);
    (odd, any::<bool>()).prop_flat_map(|(odd, gps)| {
        let mut v = vec![
            text(0, odd).prop_map(|t| ("imu.csv", t)).boxed(),
            text(1, odd).prop_map(|t| ("wheels.csv", t)).boxed(),
            text(2, odd).prop_map(|t| ("steering.csv", t)).boxed(),
        ];
        if gps {
            v.push(text(3, odd).prop_map(|t| ("gps.csv", t)).boxed());
        }
        v
    })
}

fn read_log_text(files: &[(&'static str, String)], skip: bool, from_reader: FromReader) -> String {
    let files: Vec<(&str, &[u8])> = files.iter().map(|(n, t)| (*n, t.as_bytes())).collect();
    let opts = ReadOptions {
        skip_bad_rows: skip,
        ..ReadOptions::default()
    };
    match read_log_from_bytes_with(Path::new("log"), &files, &opts, from_reader) {
        Ok(log) => format!("{log:?}"),
        Err(e) => format!("error {e}"),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// One stream's file: the same result (or error text), strict and
    /// skipping bad rows, whole-file and streamed, read in small chunks.
    #[test]
    fn fast_path_reads_as_the_csv_crate((which, text, first, k) in case()) {
        let stream = STREAMS[which].0;
        let bytes = text.as_bytes();
        for skip in [false, true] {
            let want = whole(stream, bytes, Open::Reference, skip);
            let want_streamed = streamed(stream, bytes, Open::Reference, skip);
            for fast in [Open::Fast(first.max(4), k), Open::Fast(1 << 20, 1 << 20)] {
                prop_assert_eq!(
                    &whole(stream, bytes, fast, skip), &want,
                    "whole, skip {}, {:?}", skip, fast
                );
                prop_assert_eq!(
                    &streamed(stream, bytes, fast, skip), &want_streamed,
                    "streamed, skip {}, {:?}", skip, fast
                );
            }
        }
    }

    /// A whole log directory read from memory: the same [`Log`] (or
    /// error text), strict and skipping bad rows.
    #[test]
    fn fast_path_reads_logs_as_the_csv_crate(files in log_texts()) {
        for skip in [false, true] {
            prop_assert_eq!(
                read_log_text(&files, skip, CsvInput::from_reader),
                read_log_text(&files, skip, CsvInput::from_reader_csv_crate),
                "skip {}", skip
            );
        }
    }
}
