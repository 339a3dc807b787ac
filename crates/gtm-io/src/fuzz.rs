//! A small deterministic mutation fuzzer for gtm's readers (scene, rock and targets RON,
//! particle CSV, checkpoints, the files read on resume).
//!
//! [`Mutator`] derives inputs from a corpus of valid files (the shipped files in `data/` and
//! files gtm writes) by stacking one to four mutations: bit flips, interesting bytes,
//! truncations, deletions, duplications, random insertions, splices of two corpus entries,
//! numbers replaced by huge, tiny, negative, NaN or infinite text, deep nesting of brackets,
//! huge 64-bit counts written over binary length prefixes, and repeated lines.
//! [`fuzz`] runs a reader on each input in a worker thread and stops at the first input that
//!
//! * panics (caught and reported with its message),
//! * takes longer than the timeout (a hang),
//! * or ends in an error that does not say where: an empty field, value, file or path, or an
//!   empty message.
//!
//! It returns the counts per outcome and the slowest input. The same seed gives the same
//! inputs on every machine (the portable PCG generator of [`gtm_core::rng`]).

use std::collections::BTreeMap;
use std::sync::mpsc;
use std::sync::Arc;
use std::time::{Duration, Instant};

use gtm_core::GtmError;
use rand::RngExt;

/// Inputs are cut to this size (a mutation that would make them longer is truncated).
pub const MAX_INPUT_BYTES: usize = 1 << 20;

/// Number texts that readers must refuse or accept without harm.
const NUMBERS: &[&str] = &[
    "NaN",
    "nan",
    "inf",
    "-inf",
    "+inf",
    "infinity",
    "1e308",
    "1e309",
    "-1e309",
    "1e-320",
    "0",
    "-0",
    "-0.0",
    "-1",
    "1e20",
    "4294967295",
    "4294967296",
    "18446744073709551615",
    "18446744073709551616",
    "9223372036854775807",
    "-9223372036854775808",
    "1000000000000",
    "0x10",
    "1_000",
    ".5",
    "5.",
    "1e",
    "--1",
];

/// Bytes worth setting.
const BYTES: &[u8] = b"()[]{},:;\"'\n\r\t -+.eE0919/\\#\x00\xff\xc3";

/// 64-bit words worth writing over a binary file (lengths, counts, float bits).
const WORDS: &[u64] = &[
    0,
    1,
    u64::MAX,
    u64::MAX / 2,
    1 << 32,
    1 << 40,
    1 << 62,
    0x7ff8_0000_0000_0000, // NaN
    0x7ff0_0000_0000_0000, // +inf
    0xfff0_0000_0000_0000, // -inf
    0x8000_0000_0000_0000, // -0.0
    0x0000_0000_0000_0001, // smallest subnormal
];

/// Derives fuzz inputs from a corpus; deterministic for a seed.
pub struct Mutator {
    rng: gtm_core::rng::GtmRng,
}

impl Mutator {
    /// A mutator seeded with `seed`.
    pub fn new(seed: u64) -> Self {
        Mutator {
            rng: gtm_core::rng::rng_from_seed(seed),
        }
    }

    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            self.rng.random_range(0..n)
        }
    }

    /// A new input: one corpus entry (chosen at random) with one to four mutations.
    pub fn input(&mut self, corpus: &[Vec<u8>]) -> Vec<u8> {
        let mut v = corpus[self.below(corpus.len())].clone();
        let k = 1 + self.below(4);
        for _ in 0..k {
            self.mutate(&mut v, corpus);
        }
        v.truncate(MAX_INPUT_BYTES);
        v
    }

    /// Apply one random mutation to `v` (`corpus` supplies the splices).
    pub fn mutate(&mut self, v: &mut Vec<u8>, corpus: &[Vec<u8>]) {
        let len = v.len();
        match self.below(13) {
            // Flip a bit.
            0 if len > 0 => {
                let i = self.below(len);
                v[i] ^= 1 << self.below(8);
            }
            // An interesting byte.
            1 if len > 0 => {
                let i = self.below(len);
                v[i] = BYTES[self.below(BYTES.len())];
            }
            // Truncate.
            2 => {
                let at = self.below(len + 1);
                v.truncate(at);
            }
            // Delete a range.
            3 if len > 0 => {
                let a = self.below(len);
                let b = (a + 1 + self.below(64)).min(len);
                v.drain(a..b);
            }
            // Duplicate a range.
            4 if len > 0 => {
                let a = self.below(len);
                let b = (a + 1 + self.below(256)).min(len);
                let piece = v[a..b].to_vec();
                let at = self.below(len + 1);
                v.splice(at..at, piece);
            }
            // Insert random bytes.
            5 => {
                let n = 1 + self.below(8);
                let bytes: Vec<u8> = (0..n).map(|_| self.rng.random::<u8>()).collect();
                let at = self.below(len + 1);
                v.splice(at..at, bytes);
            }
            // Splice: a prefix of this, a suffix of another entry.
            6 => {
                let other = &corpus[self.below(corpus.len())];
                let a = self.below(len + 1);
                let b = self.below(other.len() + 1);
                v.truncate(a);
                v.extend_from_slice(&other[b..]);
            }
            // Replace a number with an interesting one.
            7 | 8 => {
                let starts: Vec<usize> = (0..len)
                    .filter(|&i| v[i].is_ascii_digit() && (i == 0 || !is_number_byte(v[i - 1])))
                    .collect();
                if starts.is_empty() {
                    return self.mutate(v, corpus);
                }
                let a = starts[self.below(starts.len())];
                let b = (a..len).find(|&i| !is_number_byte(v[i])).unwrap_or(len);
                let text = NUMBERS[self.below(NUMBERS.len())].as_bytes().to_vec();
                v.splice(a..b, text);
            }
            // Deep nesting.
            9 => {
                let depth = 1 + self.below(20_000);
                let open = [b'(', b'[', b'{'][self.below(3)];
                let at = self.below(len + 1);
                v.splice(at..at, std::iter::repeat_n(open, depth));
            }
            // A huge 64-bit word over a binary field.
            10 if len >= 8 => {
                let at = self.below(len - 7);
                let w = WORDS[self.below(WORDS.len())].to_le_bytes();
                v[at..at + 8].copy_from_slice(&w);
            }
            // A line repeated many times.
            11 if len > 0 => {
                let a = self.below(len);
                let start = v[..a]
                    .iter()
                    .rposition(|&c| c == b'\n')
                    .map_or(0, |p| p + 1);
                let end = v[a..]
                    .iter()
                    .position(|&c| c == b'\n')
                    .map_or(len, |p| a + p + 1);
                let line = v[start..end].to_vec();
                let times = 1 + self.below(2000);
                let mut rep = Vec::with_capacity(line.len() * times);
                for _ in 0..times {
                    rep.extend_from_slice(&line);
                    if rep.len() > MAX_INPUT_BYTES {
                        break;
                    }
                }
                v.splice(end..end, rep);
            }
            // A 32-bit word over a binary field (u32 ids, counts).
            12 if len >= 4 => {
                let at = self.below(len - 3);
                let w = [0u32, 1, u32::MAX, 1 << 31, 65535, 65536][self.below(6)].to_le_bytes();
                v[at..at + 4].copy_from_slice(&w);
            }
            // Too short for the chosen mutation: append a random byte.
            _ => v.push(self.rng.random::<u8>()),
        }
    }
}

fn is_number_byte(c: u8) -> bool {
    c.is_ascii_digit() || matches!(c, b'.' | b'e' | b'E' | b'-' | b'+')
}

/// What a reader under test says about one input.
pub type Check = dyn Fn(&[u8]) -> Result<(), GtmError> + Send + Sync;

/// Counts of one fuzz run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FuzzStats {
    /// Inputs run.
    pub inputs: usize,
    /// Inputs the reader accepted.
    pub accepted: usize,
    /// Inputs refused with a clear error.
    pub refused: usize,
    /// Refusals per error kind (`parse`, `invalid: <field>` with indices removed, `io`, ...).
    pub kinds: BTreeMap<String, usize>,
    /// Longest time one input took \[s\].
    pub slowest_s: f64,
    /// Total time \[s\].
    pub total_s: f64,
}

/// Why a fuzz run stopped early: the input and what went wrong.
#[derive(Debug, Clone)]
pub struct Finding {
    /// Index of the input in the run.
    pub index: usize,
    /// The input.
    pub input: Vec<u8>,
    /// `panic: <message>`, `hang: ...` or `unclear error: ...`.
    pub what: String,
}

impl std::fmt::Display for Finding {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let shown = String::from_utf8_lossy(&self.input[..self.input.len().min(600)]);
        write!(
            f,
            "input {} ({} bytes): {}\n--- input (start) ---\n{shown}",
            self.index,
            self.input.len(),
            self.what
        )
    }
}

/// The error kind of `e` for [`FuzzStats::kinds`], or why the error does not say where.
fn kind_of(e: &GtmError) -> Result<String, String> {
    let strip = |s: &str| -> String {
        let mut out = String::new();
        let mut in_index = false;
        for c in s.chars() {
            match c {
                '[' => {
                    in_index = true;
                    out.push_str("[]");
                }
                ']' => in_index = false,
                _ if !in_index => out.push(c),
                _ => {}
            }
        }
        out
    };
    match e {
        GtmError::InvalidInput {
            field,
            value,
            reason,
        } => {
            if field.trim().is_empty() || value.is_empty() || reason.trim().is_empty() {
                Err(format!(
                    "an invalid-input error without field, value or reason: {e:?}"
                ))
            } else {
                Ok(format!("invalid: {}", strip(field)))
            }
        }
        GtmError::Parse { file, message, .. } => {
            if file.trim().is_empty() || message.trim().is_empty() {
                Err(format!("a parse error without file or message: {e:?}"))
            } else {
                Ok("parse".into())
            }
        }
        GtmError::Io { path, message } => {
            if path.trim().is_empty() || message.trim().is_empty() {
                Err(format!("an I/O error without path or message: {e:?}"))
            } else {
                Ok("io".into())
            }
        }
        GtmError::Unstable { what, .. } => {
            if what.trim().is_empty() {
                Err(format!("an instability without description: {e:?}"))
            } else {
                Ok("unstable".into())
            }
        }
        GtmError::TimestepTooLarge { .. } => Ok("timestep".into()),
    }
}

fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "(no message)".into()
    }
}

/// Run `check` on `inputs` inputs derived from `corpus` with the seed `seed`, each within
/// `timeout`; the corpus entries themselves come first, unmutated.
///
/// # Errors
/// The first [`Finding`]: a panic, a hang or an error that does not say where.
pub fn fuzz(
    corpus: &[Vec<u8>],
    inputs: usize,
    seed: u64,
    timeout: Duration,
    check: Arc<Check>,
) -> Result<FuzzStats, Finding> {
    assert!(!corpus.is_empty(), "fuzz: the corpus is empty");
    let (to_worker, jobs) = mpsc::channel::<Vec<u8>>();
    let (results, from_worker) = mpsc::channel::<Result<Result<(), GtmError>, String>>();
    let worker = {
        let check = Arc::clone(&check);
        std::thread::Builder::new()
            .name("fuzz-worker".into())
            .stack_size(64 << 20)
            .spawn(move || {
                for input in jobs {
                    let r =
                        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| check(&input)))
                            .map_err(|p| panic_text(&*p));
                    if results.send(r).is_err() {
                        break;
                    }
                }
            })
            .expect("spawn the fuzz worker")
    };
    let mut m = Mutator::new(seed);
    let mut stats = FuzzStats::default();
    let started = Instant::now();
    let mut finding = None;
    for index in 0..inputs {
        let input = if index < corpus.len() {
            corpus[index].clone()
        } else {
            m.input(corpus)
        };
        let t = Instant::now();
        if to_worker.send(input.clone()).is_err() {
            finding = Some(Finding {
                index,
                input,
                what: "the worker thread stopped".into(),
            });
            break;
        }
        let r = from_worker.recv_timeout(timeout);
        let dt = t.elapsed().as_secs_f64();
        stats.slowest_s = stats.slowest_s.max(dt);
        stats.inputs += 1;
        let what = match r {
            Err(_) => Some(format!("hang: no answer within {:?}", timeout)),
            Ok(Err(p)) => Some(format!("panic: {p}")),
            Ok(Ok(Ok(()))) => {
                stats.accepted += 1;
                None
            }
            Ok(Ok(Err(e))) => match kind_of(&e) {
                Ok(k) => {
                    stats.refused += 1;
                    *stats.kinds.entry(k).or_default() += 1;
                    None
                }
                Err(w) => Some(format!("unclear error: {w}")),
            },
        };
        if let Some(what) = what {
            finding = Some(Finding { index, input, what });
            break;
        }
    }
    stats.total_s = started.elapsed().as_secs_f64();
    drop(to_worker);
    match finding {
        Some(f) => Err(f),
        None => {
            let _ = worker.join();
            Ok(stats)
        }
    }
}

/// Peak resident memory of this process so far \[bytes\] (`VmHWM` of `/proc/self/status`), or
/// `None` where there is no such file.
pub fn peak_memory_bytes() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = text.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn corpus() -> Vec<Vec<u8>> {
        vec![
            b"Scene(name: \"a\", count: 12, r: 1.5e-3)\n".to_vec(),
            b"x,y,z,r\n0,0,0,1\n".to_vec(),
        ]
    }

    #[test]
    fn the_same_seed_gives_the_same_inputs() {
        let c = corpus();
        let a: Vec<Vec<u8>> = {
            let mut m = Mutator::new(7);
            (0..200).map(|_| m.input(&c)).collect()
        };
        let mut m = Mutator::new(7);
        let b: Vec<Vec<u8>> = (0..200).map(|_| m.input(&c)).collect();
        assert_eq!(a, b);
        let mut m = Mutator::new(8);
        let d: Vec<Vec<u8>> = (0..200).map(|_| m.input(&c)).collect();
        assert_ne!(a, d);
        // The mutations change the inputs, and some numbers become non-finite text.
        assert!(a.iter().filter(|v| !c.contains(v)).count() > 150);
        assert!(a.iter().any(|v| String::from_utf8_lossy(v).contains("NaN")
            || String::from_utf8_lossy(v).contains("inf")));
        assert!(a.iter().all(|v| v.len() <= MAX_INPUT_BYTES));
    }

    #[test]
    fn panics_hangs_and_unclear_errors_are_found() {
        let c = corpus();
        let ok: Arc<Check> = Arc::new(|b: &[u8]| {
            if b.len() % 2 == 0 {
                Ok(())
            } else {
                Err(GtmError::invalid("f[3].g", b.len(), "odd"))
            }
        });
        let s = fuzz(&c, 300, 1, Duration::from_secs(10), ok).unwrap();
        assert_eq!(s.inputs, 300);
        assert_eq!(s.accepted + s.refused, 300);
        assert!(s.refused > 0 && s.accepted > 0);
        assert_eq!(s.kinds.keys().collect::<Vec<_>>(), vec!["invalid: f[].g"]);

        let panics: Arc<Check> = Arc::new(|b: &[u8]| {
            assert!(!b.contains(&b'N'), "found an N");
            Ok(())
        });
        let f = fuzz(&c, 5000, 1, Duration::from_secs(10), panics).unwrap_err();
        assert!(f.what.contains("panic: found an N"), "{f}");
        assert!(f.input.contains(&b'N'));

        let unclear: Arc<Check> = Arc::new(|_: &[u8]| {
            Err(GtmError::Parse {
                file: String::new(),
                line: 0,
                message: "bad".into(),
            })
        });
        let f = fuzz(&c, 10, 1, Duration::from_secs(10), unclear).unwrap_err();
        assert!(f.what.contains("unclear error"), "{f}");

        // An input that never ends (the worker is left blocked; the run reports it).
        let hangs: Arc<Check> = Arc::new(|b: &[u8]| {
            if b.contains(&b'Q') {
                loop {
                    std::thread::park();
                }
            }
            Ok(())
        });
        let c = vec![b"Q".to_vec()];
        let f = fuzz(&c, 10, 1, Duration::from_millis(500), hangs).unwrap_err();
        assert!(f.what.starts_with("hang") && f.index == 0, "{f}");
    }

    #[test]
    fn peak_memory_is_read_where_proc_exists() {
        if std::path::Path::new("/proc/self/status").exists() {
            assert!(peak_memory_bytes().unwrap() > 1 << 20);
        }
    }
}
