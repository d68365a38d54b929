//! The pre-processed streams of one log as every pass over it reads them:
//! held in memory, or, on a log long enough for the smoothers to spill
//! (`cfg.spill`), in temporary files that each pass reads a block at a
//! time (issue 16 item 2).
//!
//! A pass reads them through [`Cursors`], one sample of each stream at a
//! time in time order ([`Streams::cursors`]): from memory when they are
//! held, from their files when they are spilled, so that a spilled log's
//! streams are never in memory whole. Held in memory, the streams stay for
//! the whole run (the self-repair's variants and re-runs read them),
//! beside each pass's states and rows; spilled, what stays is the fixes,
//! the frame ([`Streams::head`]) and each stream's first sample. The
//! records are the streams' `f64` bit patterns ([`crate::spill`]), so a
//! spilled stream reads back bit for bit as it was written and the passes
//! compute the same numbers.
use std::sync::Arc;

use super::preprocess::{ImuIn, Prepared, SteerIn, WheelsIn};
use crate::error::{Error, Result};
use crate::spill::{Cursor, SpillPolicy, SpillRecord, SpillWriter, Spilled, Stored};

/// The pre-processed streams of a log, held or spilled. Cloning shares
/// them.
#[derive(Clone)]
pub struct Streams(Arc<Inner>);

struct Inner {
    /// Held: the streams. Spilled: the fixes, the frame and the initial
    /// heading, with the IMU, wheel and steering streams empty.
    head: Arc<Prepared>,
    /// Spilled: the IMU, wheel and steering streams' files.
    files: Option<Files>,
    /// Samples of the IMU, wheel and steering streams.
    counts: [usize; 3],
    /// The first sample of each stream (what a pass starts from).
    firsts: Firsts,
}

/// The first sample of the IMU, wheel and steering streams.
#[derive(Debug, Clone, Copy, Default)]
pub struct Firsts {
    pub imu: Option<ImuIn>,
    pub wheels: Option<WheelsIn>,
    pub steer: Option<SteerIn>,
}

struct Files {
    imu: Spilled<ImuIn>,
    wheels: Spilled<WheelsIn>,
    steer: Spilled<SteerIn>,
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
        let firsts = Firsts::of(&prep);
        Streams(Arc::new(Inner {
            head: prep,
            files: None,
            counts,
            firsts,
        }))
    }

    /// The IMU, wheel and steering streams written to temporary files
    /// ([`crate::spill`]) and freed (when `prep` is not shared); the error:
    /// a file that could not be made or written (a full disk).
    pub fn spilled(prep: Arc<Prepared>) -> Result<Self> {
        let imu = spill(&prep.imu)?;
        Self::spilled_with(&prep, imu)
    }

    /// `prep`'s wheel and steering streams spilled beside its IMU stream
    /// `imu`, already in its file (`prep.imu` is not read).
    fn spilled_with(prep: &Prepared, imu: Spilled<ImuIn>) -> Result<Self> {
        let counts = [imu.len(), prep.wheels.len(), prep.steer.len()];
        let mut firsts = Firsts::of(prep);
        firsts.imu = Cursor::in_time_order(&imu).take();
        let files = Files {
            imu,
            wheels: spill(&prep.wheels)?,
            steer: spill(&prep.steer)?,
        };
        let head = with_streams(prep, Vec::new(), Vec::new(), Vec::new());
        Ok(Streams(Arc::new(Inner {
            head: Arc::new(head),
            files: Some(files),
            counts,
            firsts,
        })))
    }

    /// The streams of a log as its run reads them: held, or spilled when
    /// the dynamics smoother of a pass over them would spill its steps
    /// (`policy`, [`Self::smoother_steps`]); the error as [`Self::spilled`]'s.
    pub fn for_log(prep: Arc<Prepared>, policy: &SpillPolicy) -> Result<Self> {
        let steps = Self::smoother_steps(prep.imu.len(), prep.gps.len());
        if policy.spills(steps) {
            Self::spilled(prep)
        } else {
            Ok(Self::held(prep))
        }
    }

    /// [`Self::for_log`] of streams whose IMU stream was pre-processed
    /// apart (`prep.imu` is empty): held in memory, or already in a
    /// temporary file, and then the others are spilled too.
    pub fn of_parts(prep: Arc<Prepared>, imu: Stored<ImuIn>, policy: &SpillPolicy) -> Result<Self> {
        match imu {
            Stored::Held(v) => {
                let mut prep = Arc::unwrap_or_clone(prep);
                prep.imu = v;
                Self::for_log(Arc::new(prep), policy)
            }
            Stored::Spilled(file) => Self::spilled_with(&prep, file),
        }
    }

    /// Steps the dynamics smoother of a pass stores for `imu` IMU samples
    /// and `fixes` fixes (each, and its first and last): past
    /// [`SpillPolicy`]'s bound it spills, and so do the streams.
    pub fn smoother_steps(imu: usize, fixes: usize) -> usize {
        imu + fixes + 2
    }

    /// Whether the streams are in temporary files.
    pub fn is_spilled(&self) -> bool {
        self.0.files.is_some()
    }

    /// The fixes, the frame, the initial heading and the anchor; held, the
    /// whole streams, spilled, with the IMU, wheel and steering streams
    /// empty (their lengths: [`Self::imu_len`], [`Self::wheels_len`],
    /// [`Self::steer_len`]; their samples: [`Self::cursors`]).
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

    /// The first sample of each stream.
    pub fn firsts(&self) -> Firsts {
        self.0.firsts
    }

    /// The three streams from their first sample, in time order: from
    /// memory, or read from their files a block at a time.
    pub fn cursors(&self) -> Cursors<'_> {
        match &self.0.files {
            None => Cursors::held(&self.0.head),
            Some(f) => Cursors {
                imu: Cursor::in_time_order(&f.imu),
                wheels: Cursor::in_time_order(&f.wheels),
                steer: Cursor::in_time_order(&f.steer),
            },
        }
    }
}

impl Firsts {
    /// The first samples of `p`'s streams.
    pub fn of(p: &Prepared) -> Self {
        Firsts {
            imu: p.imu.first().copied(),
            wheels: p.wheels.first().copied(),
            steer: p.steer.first().copied(),
        }
    }
}

/// The IMU, wheel and steering streams of one pass, each a [`Cursor`].
pub struct Cursors<'a> {
    pub imu: Cursor<'a, ImuIn>,
    pub wheels: Cursor<'a, WheelsIn>,
    pub steer: Cursor<'a, SteerIn>,
}

impl<'a> Cursors<'a> {
    /// `p`'s streams, read from memory.
    pub fn held(p: &'a Prepared) -> Self {
        Cursors {
            imu: Cursor::held(&p.imu),
            wheels: Cursor::held(&p.wheels),
            steer: Cursor::held(&p.steer),
        }
    }

    /// The first read error of any of the three files (which ends its
    /// stream early), once the pass has read them.
    pub fn failed(&mut self) -> Option<Error> {
        let imu = self.imu.failed();
        let wheels = self.wheels.failed();
        imu.or(wheels).or(self.steer.failed())
    }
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
fn spill<R: SpillRecord>(records: &[R]) -> Result<Spilled<R>> {
    let mut w = SpillWriter::new(R::LEN, records.len())?;
    for r in records {
        w.push(r);
    }
    Ok(Spilled::in_order(w.finish()?.into_file()))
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

    /// Spilled and read back (twice: the files are read again each time),
    /// the streams are the held ones bit for bit, NaN payloads and signed zeros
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
        let bits = |imu: &[ImuIn], wheels: &[WheelsIn], steer: &[SteerIn]| -> Vec<u64> {
            let mut v = Vec::new();
            for r in imu {
                v.extend([r.t, r.ay, r.gz].map(f64::to_bits));
            }
            for r in wheels {
                v.push(r.t.to_bits());
                v.extend(r.v.map(f64::to_bits));
            }
            for r in steer {
                v.push(r.t.to_bits());
                v.extend(r.delta.map(f64::to_bits));
            }
            v
        };
        let read = |s: &Streams| {
            let mut c = s.cursors();
            let imu: Vec<ImuIn> = std::iter::from_fn(|| c.imu.take()).collect();
            let wheels: Vec<WheelsIn> = std::iter::from_fn(|| c.wheels.take()).collect();
            let steer: Vec<SteerIn> = std::iter::from_fn(|| c.steer.take()).collect();
            assert!(c.failed().is_none());
            bits(&imu, &wheels, &steer)
        };
        let whole = bits(&want.imu, &want.wheels, &want.steer);
        for _ in 0..2 {
            assert_eq!(read(&s), whole);
        }
        assert_eq!(s.head().frame, want.frame);
        let f = s.firsts();
        assert_eq!(f.imu.map(|r| r.t), Some(0.0));
        assert_eq!(f.steer.map(|r| r.delta[0]), Some(0.0));
        let held = Streams::held(Arc::clone(&want));
        assert!(!held.is_spilled());
        assert_eq!(read(&held), whole);
    }
}
