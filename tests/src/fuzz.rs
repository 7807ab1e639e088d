//! Seeded fuzzing of the parsers of outside bytes, on stable Rust as ordinary tests.
//!
//! A [`Target`] is a valid input and what is known of its structure (where its parts begin,
//! where its length fields are, its tokens, how to repair its checksum). Case `i` of a run
//! is a function of the seed and `i` alone ([`Target::case`]): random bytes, truncations at
//! every length class, single- and multi-byte mutations, length fields set huge, splices of
//! tokens; with a checksum repaired or not. [`run`] feeds [`fuzz_cases`] of them to a check,
//! and when a check fails or panics, names the case (its index, kind and first bytes), keeps
//! its bytes in a file under the temporary directory, and says how to rerun just it
//! (`YANA_FUZZ_CASE=i`).
//!
//! [`PeakAlloc`] is a global allocator that records the largest single allocation of each
//! thread, so a check can assert that no length read from the input was allocated before it
//! was checked against the input's size.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use yana_shared::rng::Rng;

/// Inputs per parser: 10,000, or 1,000,000 with `YANA_FUZZ_LONG=1`.
pub fn fuzz_cases() -> usize {
    if std::env::var("YANA_FUZZ_LONG").is_ok_and(|v| v == "1") { 1_000_000 } else { 10_000 }
}

/// The cases to run: `0..cases`, or only the one `YANA_FUZZ_CASE` names.
fn case_range(cases: usize) -> std::ops::Range<usize> {
    match std::env::var("YANA_FUZZ_CASE").ok().and_then(|v| v.parse::<usize>().ok()) {
        Some(i) => i..i + 1,
        None => 0..cases,
    }
}

/// A length (or count) field of a binary format.
#[derive(Clone, Copy, Debug)]
pub struct LengthField {
    /// Its offset in the valid input.
    pub offset: usize,
    /// Its width in bytes (little-endian), or 0 for a bincode varint (one byte below 251 in the
    /// valid input, replaced by a 251/252/253 marker and 2, 4 or 8 bytes).
    pub width: usize,
}

impl LengthField {
    /// A little-endian field of `width` bytes at `offset`.
    pub fn le(offset: usize, width: usize) -> Self {
        Self { offset, width }
    }

    /// A bincode varint at `offset`.
    pub fn varint(offset: usize) -> Self {
        Self { offset, width: 0 }
    }
}

/// A valid input of a parser and what is known of its structure.
pub struct Target<'a> {
    /// A valid input.
    pub valid: Vec<u8>,
    /// Offsets where parts of it begin (header end, each part): truncations land on and
    /// next to them.
    pub boundaries: Vec<usize>,
    /// Its length and count fields, for setting them huge.
    pub length_fields: Vec<LengthField>,
    /// Tokens worth splicing in (keys, keywords, extreme numbers of a text format).
    pub tokens: Vec<&'a [u8]>,
    /// Whether it is text: mutations then mostly draw printable bytes and tokens.
    pub text: bool,
    /// Repairs a checksum after a mutation, so that mutated cases get past it to the parsing
    /// behind it.
    pub repair: Option<&'a dyn Fn(&mut Vec<u8>)>,
    /// One in this many mutated cases is repaired (1: every one).
    pub repair_one_in: usize,
}

/// One generated input.
#[derive(Clone, Debug)]
pub struct Case {
    /// How it was made, for the report.
    pub kind: &'static str,
    /// The bytes.
    pub bytes: Vec<u8>,
}

/// Lengths worth truncating at or generating: small ones, powers of two and their
/// neighbours.
fn length_classes(max: usize) -> Vec<usize> {
    let mut v: Vec<usize> = (0..=16).collect();
    let mut p = 32;
    while p <= max.max(32) {
        v.extend([p - 1, p, p + 1]);
        p *= 2;
    }
    v.retain(|&l| l <= max);
    v
}

const PRINTABLE: &[u8] = b" \t\n\r\"'#=[]{},.+-_:0123456789abcdefxyzAEINFT";
const INTERESTING_BYTES: [u8; 8] = [0, 1, 0x7f, 0x80, 0xfe, 0xff, b'"', b'\n'];
const HUGE: [u64; 10] = [u64::MAX, u64::MAX - 1, 1 << 63, (1 << 63) - 1, 1 << 32, u32::MAX as u64, (1 << 31) - 1, 1 << 40, 1 << 30, 0];

impl Target<'_> {
    /// Case `i` under `seed`.
    pub fn case(&self, seed: u64, i: usize) -> Case {
        let mut rng = Rng::stream(seed, i as u64);
        let valid = &self.valid;
        // The kinds in turn, so that every kind gets a fair share of any number of cases.
        let (kind, mut bytes, repairable) = match i % 8 {
            0 => ("random bytes", self.random_bytes(&mut rng), false),
            1 => ("truncated", self.truncated(&mut rng, i / 8), false),
            2 => ("one byte changed", self.mutated(&mut rng, 1), true),
            3 | 4 => {
                let n = 2 + rng.below(15);
                ("several bytes changed", self.mutated(&mut rng, n), true)
            }
            5 => ("spliced", self.spliced(&mut rng), true),
            6 if !self.length_fields.is_empty() => ("length field huge", self.huge_length(&mut rng), true),
            6 => ("token replaced", self.token_replaced(&mut rng), true),
            _ => {
                // A mutated truncation, or a valid input with trailing bytes.
                let mut b = if rng.below(2) == 0 { self.truncated(&mut rng, i / 8) } else { valid.clone() };
                let extra = 1 + rng.below(32);
                b.extend((0..extra).map(|_| self.byte(&mut rng)));
                ("truncated or extended, then changed", b, true)
            }
        };
        if repairable && rng.below(self.repair_one_in.max(1)) == 0 {
            if let Some(repair) = self.repair {
                repair(&mut bytes);
            }
        }
        Case { kind, bytes }
    }

    fn byte(&self, rng: &mut Rng) -> u8 {
        if self.text && rng.below(4) != 0 {
            PRINTABLE[rng.below(PRINTABLE.len())]
        } else if rng.below(4) == 0 {
            INTERESTING_BYTES[rng.below(INTERESTING_BYTES.len())]
        } else {
            rng.below(256) as u8
        }
    }

    fn random_bytes(&self, rng: &mut Rng) -> Vec<u8> {
        let classes = length_classes(2 * self.valid.len().max(64));
        let len = match rng.below(3) {
            0 => classes[rng.below(classes.len())],
            1 => rng.below(self.valid.len() + 64),
            _ => self.valid.len(),
        };
        let mut b: Vec<u8> = (0..len).map(|_| self.byte(rng)).collect();
        // Sometimes the valid input's first bytes (a magic number, a first key), so the
        // parser gets past its first check.
        if rng.below(2) == 0 {
            let keep = rng.below(self.valid.len().min(b.len()) + 1).min(24);
            b[..keep].copy_from_slice(&self.valid[..keep]);
        }
        b
    }

    /// Every length in turn while they last (small inputs are cut at every length), then
    /// lengths on the classes and boundaries and at random.
    fn truncated(&self, rng: &mut Rng, k: usize) -> Vec<u8> {
        let n = self.valid.len();
        let len = if k < n {
            k
        } else {
            match rng.below(3) {
                0 => {
                    let c = length_classes(n);
                    c[rng.below(c.len())]
                }
                1 if !self.boundaries.is_empty() => {
                    let b = self.boundaries[rng.below(self.boundaries.len())] as i64 + rng.below(5) as i64 - 2;
                    b.clamp(0, n as i64) as usize
                }
                _ => rng.below(n + 1),
            }
        };
        self.valid[..len.min(n)].to_vec()
    }

    fn mutated(&self, rng: &mut Rng, changes: usize) -> Vec<u8> {
        let mut b = self.valid.clone();
        if b.is_empty() {
            return b;
        }
        // Mostly near the start, where the headers and first keys are, or just after a
        // boundary, where a part's header is.
        let bounds = &self.boundaries;
        let at = |rng: &mut Rng, len: usize| match rng.below(3) {
            0 => rng.below(len.min(128)),
            1 if !bounds.is_empty() => (bounds[rng.below(bounds.len())] + rng.below(256)).min(len - 1),
            _ => rng.below(len),
        };
        for _ in 0..changes {
            let i = at(rng, b.len());
            b[i] = match rng.below(3) {
                0 => b[i] ^ (1 << rng.below(8)),
                _ => self.byte(rng),
            };
        }
        b
    }

    fn spliced(&self, rng: &mut Rng) -> Vec<u8> {
        let mut b = self.valid.clone();
        let at = rng.below(b.len() + 1);
        match rng.below(4) {
            // Delete a range.
            0 => {
                let end = (at + 1 + rng.below(64)).min(b.len());
                b.drain(at..end);
            }
            // Insert a token or random bytes.
            1 | 2 => {
                let ins: Vec<u8> = if !self.tokens.is_empty() && rng.below(3) != 0 {
                    self.tokens[rng.below(self.tokens.len())].to_vec()
                } else {
                    (0..1 + rng.below(16)).map(|_| self.byte(rng)).collect()
                };
                b.splice(at..at, ins);
            }
            // Repeat a range of it.
            _ => {
                let end = (at + 1 + rng.below(256)).min(b.len());
                let copy = b[at..end].to_vec();
                let reps = 1 + rng.below(4);
                for _ in 0..reps {
                    b.splice(end..end, copy.iter().copied());
                }
            }
        }
        b
    }

    fn huge_length(&self, rng: &mut Rng) -> Vec<u8> {
        let mut b = self.valid.clone();
        let f = self.length_fields[rng.below(self.length_fields.len())];
        let v = match rng.below(4) {
            0 => self.valid.len() as u64 + rng.below(3) as u64,
            1 => rng.next_u64() >> rng.below(64),
            _ => HUGE[rng.below(HUGE.len())],
        };
        if f.width == 0 && f.offset < b.len() {
            let mut enc = match rng.below(3) {
                0 => vec![251, v as u8, (v >> 8) as u8],
                1 => [252].into_iter().chain((v as u32).to_le_bytes()).collect(),
                _ => [253].into_iter().chain(v.to_le_bytes()).collect(),
            };
            if enc.len() == 3 && v < 251 {
                enc = vec![v as u8];
            }
            b.splice(f.offset..f.offset + 1, enc);
        } else if f.width > 0 && f.offset + f.width <= b.len() {
            b[f.offset..f.offset + f.width].copy_from_slice(&v.to_le_bytes()[..f.width]);
        }
        b
    }

    /// A token (a number, say) replaced by another: the text formats' "length set huge".
    fn token_replaced(&self, rng: &mut Rng) -> Vec<u8> {
        let mut b = self.valid.clone();
        if self.tokens.is_empty() || b.is_empty() {
            return self.mutated(rng, 1);
        }
        // Replace the run of digits (or of word characters) around a random position.
        let word = |c: u8| c.is_ascii_alphanumeric() || c == b'.' || c == b'-' || c == b'_';
        let mut s = rng.below(b.len());
        while s > 0 && word(b[s - 1]) {
            s -= 1;
        }
        let mut e = s;
        while e < b.len() && word(b[e]) {
            e += 1;
        }
        let tok = self.tokens[rng.below(self.tokens.len())];
        b.splice(s..e.max(s), tok.iter().copied());
        b
    }
}

/// Reports the case being checked if the check panics (no `catch_unwind`: the panic itself
/// fails the test, this says which input caused it).
struct Reporter<'a> {
    name: &'a str,
    seed: u64,
    index: usize,
    case: &'a Case,
}

impl Drop for Reporter<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("{}", describe(self.name, self.seed, self.index, self.case));
        }
    }
}

/// Says which case failed, and keeps its bytes in a file (a valid input that is not the same
/// in every process, a checkpoint with burn's random parameter ids, say, makes the file the
/// only exact copy).
fn describe(name: &str, seed: u64, index: usize, case: &Case) -> String {
    let head: String = case.bytes.iter().take(96).map(|b| format!("{b:02x}")).collect();
    let file: String = name.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '-' }).collect();
    let saved = std::env::temp_dir().join(format!("yana-fuzz-failed-{file}-{index}.bin"));
    let kept = match std::fs::write(&saved, &case.bytes) {
        Ok(()) => format!("input kept in {}", saved.display()),
        Err(e) => format!("input not kept: {e}"),
    };
    format!(
        "fuzz {name}: case {index} of seed {seed:#x} ({}, {} bytes, starting {head}; {kept}); rerun it alone with YANA_FUZZ_CASE={index}",
        case.kind,
        case.bytes.len()
    )
}

/// Statistics of a run, for the test's output.
#[derive(Clone, Debug, Default)]
pub struct Stats {
    /// Cases run.
    pub cases: usize,
    /// Cases the parser accepted.
    pub accepted: usize,
    /// The largest single allocation of any case, in bytes (0 without [`PeakAlloc`]).
    pub peak_alloc: usize,
}

/// What a check says about one input: accepted, or refused with an error that passed the
/// check's invariants.
pub type Verdict = Result<bool, String>;

/// Runs [`fuzz_cases`] cases of `target` under `seed` through `check`, which returns
/// `Ok(true)` when the parser accepted the input, `Ok(false)` when it refused it properly,
/// and `Err(why)` when an invariant broke. Asserts that no case allocated more than
/// `max_alloc(input length)` in one allocation (where [`PeakAlloc`] is the global allocator).
pub fn run(name: &str, target: &Target, seed: u64, max_alloc: impl Fn(usize) -> usize, check: impl FnMut(&[u8]) -> Verdict) -> Stats {
    run_n(name, target, seed, fuzz_cases(), max_alloc, check)
}

/// [`run`] with `cases` cases instead of [`fuzz_cases`] (for inputs too costly for that many).
pub fn run_n(name: &str, target: &Target, seed: u64, cases: usize, max_alloc: impl Fn(usize) -> usize, mut check: impl FnMut(&[u8]) -> Verdict) -> Stats {
    let mut stats = Stats::default();
    for i in case_range(cases) {
        let case = target.case(seed, i);
        let reporter = Reporter { name, seed, index: i, case: &case };
        PEAK.with(|p| p.set(0));
        let verdict = check(&case.bytes);
        let peak = PEAK.with(Cell::get);
        drop(reporter);
        match verdict {
            Ok(accepted) => stats.accepted += usize::from(accepted),
            Err(why) => panic!("{}: {why}", describe(name, seed, i, &case)),
        }
        let bound = max_alloc(case.bytes.len());
        assert!(peak <= bound, "{}: allocated {peak} bytes at once, more than the {bound} allowed", describe(name, seed, i, &case));
        stats.peak_alloc = stats.peak_alloc.max(peak);
        stats.cases += 1;
    }
    stats
}

/// Checks that an error's message names `name` (the file).
pub fn names(e: &dyn std::fmt::Display, name: &str) -> Verdict {
    let m = e.to_string();
    if m.contains(name) { Ok(false) } else { Err(format!("the error does not name {name}: {m}")) }
}

thread_local! {
    static PEAK: Cell<usize> = const { Cell::new(0) };
}

/// The system allocator, recording the largest single allocation of each thread: install
/// it with `#[global_allocator] static A: PeakAlloc = PeakAlloc;` in a test binary.
pub struct PeakAlloc;

fn note(size: usize) {
    // `try_with`: a thread being torn down has no peak to record.
    let _ = PEAK.try_with(|p| {
        if size > p.get() {
            p.set(size);
        }
    });
}

// SAFETY: every call is passed on unchanged to the system allocator; the bookkeeping touches
// a thread-local `Cell` of a type without a destructor, which never allocates.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for PeakAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note(layout.size());
        // SAFETY: the caller's contract for `alloc` is passed on.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note(layout.size());
        // SAFETY: as above.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note(new_size);
        // SAFETY: as above.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cases_are_a_function_of_seed_and_index_and_every_kind_occurs() {
        let t = Target { valid: b"hello = 1\nworld = 2\n".to_vec(), boundaries: vec![10], length_fields: vec![], tokens: vec![b"999"], text: true, repair: None, repair_one_in: 1 };
        let a: Vec<_> = (0..64).map(|i| t.case(7, i).bytes).collect();
        let b: Vec<_> = (0..64).map(|i| t.case(7, i).bytes).collect();
        assert_eq!(a, b);
        let kinds: std::collections::BTreeSet<_> = (0..64).map(|i| t.case(7, i).kind).collect();
        assert_eq!(kinds.len(), 7, "{kinds:?}");
        // The first cases of the truncation kind cut at every length.
        let cuts: Vec<usize> = (0..t.valid.len()).map(|k| t.case(7, 8 * k + 1).bytes.len()).collect();
        assert_eq!(cuts, (0..t.valid.len()).collect::<Vec<_>>());
    }

    #[test]
    fn a_failing_case_is_named_and_kept() {
        let t = Target { valid: b"0123456789".to_vec(), boundaries: vec![], length_fields: vec![], tokens: vec![], text: false, repair: None, repair_one_in: 1 };
        let mut n = 0;
        let failed = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            run_n("self test", &t, 1, 10, |_| usize::MAX, |_| {
                n += 1;
                if n == 4 { Err("broken".into()) } else { Ok(false) }
            })
        }));
        let message = *failed.expect_err("case 3 fails").downcast::<String>().expect("a message");
        assert!(message.contains("case 3 of seed 0x1") && message.contains("broken"), "{message}");
        let kept = std::env::temp_dir().join("yana-fuzz-failed-self-test-3.bin");
        assert_eq!(std::fs::read(&kept).expect("kept"), t.case(1, 3).bytes);
        std::fs::remove_file(kept).expect("clean");
    }
}
