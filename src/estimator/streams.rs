//! The pre-processed streams of one log as every pass over it reads them:
//! held in memory, or, on a log long enough for the smoothers to spill
//! (`cfg.spill`), spilled to a temporary file and loaded for each pass
//! (issue 16 item 2).
//!
//! A pass holds its loaded copy only through its forward dynamics pass
//! ([`super::dynamics::run_method_on`]): the backward pass, the
//! navigation KF and the rows run without it. Held in memory, the streams
//! stay for the whole run (the self-repair's variants and re-runs read
//! them), beside each pass's states and rows; spilled, what stays is the
//! fixes and the frame ([`Streams::head`]), and the streams are in memory
//! only while a forward pass reads them. The records are the streams'
//! `f64` bit patterns ([`crate::spill`]), so a loaded copy is bit for bit
//! the one that was spilled and the passes compute the same numbers.
use std::sync::{Arc, Mutex};

use super::preprocess::{ImuIn, Prepared, SteerIn, WheelsIn};
use crate::error::Result;
use crate::spill::{SpillReader, SpillRecord, SpillWriter};

/// The pre-processed streams of a log, held or spilled. Cloning shares
/// them.
#[derive(Clone)]
pub struct Streams(Arc<Inner>);

struct Inner {
    /// Held: the streams. Spilled: the fixes, the frame and the initial
    /// heading, with the IMU, wheel and steering streams empty.
    head: Arc<Prepared>,
    /// Spilled: the IMU, wheel and steering streams' files.
    files: Option<Mutex<Files>>,
    /// Samples of the IMU, wheel and steering streams.
    counts: [usize; 3],
}

struct Files {
    imu: SpillReader,
    wheels: SpillReader,
    steer: SpillReader,
}

impl std::fmt::Debug for Streams {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Streams")
            .field("spilled", &self.is_spilled())
            .field("counts", &self.0.counts)
            .finish()
    }
}

impl Streams {
    /// The streams held in memory.
    pub fn held(prep: Arc<Prepared>) -> Self {
        let counts = [prep.imu.len(), prep.wheels.len(), prep.steer.len()];
        Streams(Arc::new(Inner {
            head: prep,
            files: None,
            counts,
        }))
    }

    /// The IMU, wheel and steering streams written to temporary files
    /// ([`crate::spill`]) and freed (when `prep` is not shared); the error:
    /// a file that could not be made or written (a full disk).
    pub fn spilled(prep: Arc<Prepared>) -> Result<Self> {
        let counts = [prep.imu.len(), prep.wheels.len(), prep.steer.len()];
        let files = Files {
            imu: spill(&prep.imu)?,
            wheels: spill(&prep.wheels)?,
            steer: spill(&prep.steer)?,
        };
        let head = with_streams(&prep, Vec::new(), Vec::new(), Vec::new());
        drop(prep);
        Ok(Streams(Arc::new(Inner {
            head: Arc::new(head),
            files: Some(Mutex::new(files)),
            counts,
        })))
    }

    /// Whether the streams are in temporary files.
    pub fn is_spilled(&self) -> bool {
        self.0.files.is_some()
    }

    /// The fixes, the frame, the initial heading and the anchor; held, the
    /// whole streams, spilled, with the IMU, wheel and steering streams
    /// empty (their lengths: [`Self::imu_len`], [`Self::wheels_len`],
    /// [`Self::steer_len`]).
    pub fn head(&self) -> &Prepared {
        &self.0.head
    }

    /// IMU samples.
    pub fn imu_len(&self) -> usize {
        self.0.counts[0]
    }

    /// Wheel-speed samples.
    pub fn wheels_len(&self) -> usize {
        self.0.counts[1]
    }

    /// Steering samples.
    pub fn steer_len(&self) -> usize {
        self.0.counts[2]
    }

    /// The whole streams: held, shared; spilled, read back from their
    /// files (a copy of the pass's own, freed when it drops it). The
    /// error: a file that could not be read.
    pub fn load(&self) -> Result<Arc<Prepared>> {
        let Some(files) = &self.0.files else {
            return Ok(Arc::clone(&self.0.head));
        };
        let mut f = files.lock().unwrap_or_else(|e| e.into_inner());
        let [ni, nw, ns] = self.0.counts;
        let (imu, wheels) = (mapped(&mut f.imu, ni)?, mapped(&mut f.wheels, nw)?);
        let steer = mapped(&mut f.steer, ns)?;
        Ok(Arc::new(with_streams(&self.0.head, imu, wheels, steer)))
    }
}

/// Bytes from which glibc's allocator maps an allocation from the system
/// on its own, whatever its adaptive threshold has risen to (its
/// `DEFAULT_MMAP_THRESHOLD_MAX` on 64-bit targets).
const MAPPED_MIN_BYTES: usize = 32 << 20;

/// The `n` records of `file`, in a vector of at least [`MAPPED_MIN_BYTES`]
/// of capacity. Smaller, glibc serves it from its heap, and when the pass
/// drops it, what was allocated after it keeps that memory resident (a
/// hole the process cannot hand back); mapped on its own, it is handed
/// back whole. Capacity never written is never resident.
fn mapped<R: SpillRecord>(file: &mut SpillReader, n: usize) -> Result<Vec<R>> {
    let size = std::mem::size_of::<R>().max(1);
    let mut v = Vec::with_capacity(n.max(MAPPED_MIN_BYTES.div_ceil(size)));
    file.read_forward_into(&mut v)?;
    Ok(v)
}

/// `p`'s fixes, frame, heading and anchor with the IMU, wheel and steering
/// streams given (`p`'s own are not copied).
fn with_streams(
    p: &Prepared,
    imu: Vec<ImuIn>,
    wheels: Vec<WheelsIn>,
    steer: Vec<SteerIn>,
) -> Prepared {
    Prepared {
        imu,
        wheels,
        steer,
        gps: p.gps.clone(),
        frame: p.frame,
        heading0: p.heading0,
        heading0_sd: p.heading0_sd,
        anchor: p.anchor,
    }
}

/// One stream written to a temporary file.
fn spill<R: SpillRecord>(records: &[R]) -> Result<SpillReader> {
    let mut w = SpillWriter::new(R::LEN, records.len())?;
    for r in records {
        w.push(r);
    }
    w.finish()
}

impl SpillRecord for ImuIn {
    const LEN: usize = 3;
    fn store(&self, out: &mut [f64]) {
        out.copy_from_slice(&[self.t, self.ay, self.gz]);
    }
    fn load(src: &[f64]) -> Self {
        ImuIn {
            t: src[0],
            ay: src[1],
            gz: src[2],
        }
    }
}

/// A time and four numbers: the wheel and steering samples' layout.
fn store5(t: f64, v: &[f64; 4], out: &mut [f64]) {
    out[0] = t;
    out[1..5].copy_from_slice(v);
}

/// [`store5`] read back.
fn load5(src: &[f64]) -> (f64, [f64; 4]) {
    (src[0], [src[1], src[2], src[3], src[4]])
}

impl SpillRecord for WheelsIn {
    const LEN: usize = 5;
    fn store(&self, out: &mut [f64]) {
        store5(self.t, &self.v, out);
    }
    fn load(src: &[f64]) -> Self {
        let (t, v) = load5(src);
        WheelsIn { t, v }
    }
}

impl SpillRecord for SteerIn {
    const LEN: usize = 5;
    fn store(&self, out: &mut [f64]) {
        store5(self.t, &self.delta, out);
    }
    fn load(src: &[f64]) -> Self {
        let (t, delta) = load5(src);
        SteerIn { t, delta }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Spilled and loaded (twice: the files are read whole each time), the
    /// streams are the held ones bit for bit, NaN payloads and signed zeros
    /// included; the head keeps the fixes and frame without the streams.
    #[test]
    fn spilled_streams_load_back_bit_for_bit() {
        let n = 2 * crate::spill::READ_BLOCK_RECORDS + 5;
        let odd = |i: usize| f64::from_bits(0x7ff8_0000_0000_0001 + i as u64);
        let prep = Prepared {
            imu: (0..n)
                .map(|i| ImuIn {
                    t: i as f64 * 0.01,
                    ay: odd(i),
                    gz: if i % 2 == 0 { -0.0 } else { 1e-300 * i as f64 },
                })
                .collect(),
            wheels: (0..n / 2)
                .map(|i| WheelsIn {
                    t: i as f64 * 0.02,
                    v: [1.0, -0.0, odd(i), i as f64 / 3.0],
                })
                .collect(),
            steer: (0..7)
                .map(|i| SteerIn {
                    t: i as f64,
                    delta: [0.1 * i as f64, odd(i), 0.0, -1.0],
                })
                .collect(),
            gps: Vec::new(),
            frame: crate::geo::LocalFrame::new(57.0, 18.0, 10.0, 0.5),
            heading0: Some(0.5),
            heading0_sd: None,
            anchor: None,
        };
        let want = Arc::new(prep);
        let s = Streams::spilled(Arc::clone(&want)).expect("spilled");
        assert!(s.is_spilled());
        assert_eq!((s.imu_len(), s.wheels_len(), s.steer_len()), (n, n / 2, 7));
        assert!(s.head().imu.is_empty() && s.head().heading0 == Some(0.5));
        let bits = |p: &Prepared| -> Vec<u64> {
            let mut v = Vec::new();
            for r in &p.imu {
                v.extend([r.t, r.ay, r.gz].map(f64::to_bits));
            }
            for r in &p.wheels {
                v.push(r.t.to_bits());
                v.extend(r.v.map(f64::to_bits));
            }
            for r in &p.steer {
                v.push(r.t.to_bits());
                v.extend(r.delta.map(f64::to_bits));
            }
            v
        };
        for _ in 0..2 {
            let got = s.load().expect("loaded");
            assert_eq!(bits(&got), bits(&want));
            assert_eq!(got.frame, want.frame);
        }
        let held = Streams::held(Arc::clone(&want));
        assert!(!held.is_spilled());
        assert!(Arc::ptr_eq(&held.load().expect("held"), &want));
    }
}
