//! Fault points for the tests that stop a run from outside (SIGKILL) at a chosen moment.
//!
//! The environment variable `GTM_FAULT` names one point, optionally a text its detail must
//! contain and the occurrence: `POINT[@DETAIL][#N]` (N from 1, default 1), e.g.
//! `GTM_FAULT=atomic-before-rename@checkpoint.bin#2`. When the run passes that point for the
//! N-th time it writes `GTM_FAULT_PAUSED POINT DETAIL` on its own line to standard error and
//! waits there until it is killed. Without the variable a point costs one look at a cached
//! value.
//!
//! | point | where | detail |
//! |---|---|---|
//! | `atomic-before-rename` | [`crate::write_atomic`]: the temporary file is written and synced, not yet renamed | the target's file name |
//! | `stage-between-renames` | a lab run directory being put in place: the previous run moved aside, the new one not yet moved in | the run directory |
//! | `stage-before-commit` | every file of a lab run directory written, before it is put in place | the run directory |
//! | `run-locked` | the run directory is locked, nothing written yet | the run directory |

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;

struct Spec {
    point: String,
    detail: Option<String>,
    nth: u64,
}

static SPEC: OnceLock<Option<Spec>> = OnceLock::new();
static HITS: AtomicU64 = AtomicU64::new(0);

fn spec() -> Option<&'static Spec> {
    SPEC.get_or_init(|| {
        let v = std::env::var("GTM_FAULT").ok()?;
        let (rest, nth) = match v.rsplit_once('#') {
            Some((r, n)) => (r.to_string(), n.parse().unwrap_or(1)),
            None => (v.clone(), 1),
        };
        let (point, detail) = match rest.split_once('@') {
            Some((p, d)) => (p.to_string(), Some(d.to_string())),
            None => (rest, None),
        };
        Some(Spec {
            point,
            detail,
            nth: nth.max(1),
        })
    })
    .as_ref()
}

/// Pass the fault point `point` with `detail` (see the module docs).
pub fn point(point: &str, detail: &str) {
    let Some(s) = spec() else {
        return;
    };
    if s.point != point
        || s.detail
            .as_ref()
            .is_some_and(|d| !detail.contains(d.as_str()))
    {
        return;
    }
    if HITS.fetch_add(1, Ordering::SeqCst) + 1 != s.nth {
        return;
    }
    eprintln!("\nGTM_FAULT_PAUSED {point} {detail}");
    loop {
        std::thread::park();
    }
}
