//! A request to stop planning early, shared between the caller and the planner's
//! threads: the Python package sets it when Ctrl-C arrives, and every planner loop
//! (an update of the climb, a start of the portfolio, a step of the closed loop, a
//! start of a sweep) looks at it and returns what it has. A plan cut short is not
//! a result: whoever cancels throws it away.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Never set unless made with `Cancel::new` and then `cancel`led. Cloning shares
/// the flag.
#[derive(Clone, Debug, Default)]
pub struct Cancel(Option<Arc<AtomicBool>>);

impl Cancel {
    /// A flag that `cancel` sets.
    pub fn new() -> Cancel {
        Cancel(Some(Arc::new(AtomicBool::new(false))))
    }

    /// A flag no one can set: planning runs to its end (the default).
    pub fn never() -> Cancel {
        Cancel(None)
    }

    /// Asks every holder to stop.
    pub fn cancel(&self) {
        if let Some(flag) = &self.0 {
            flag.store(true, Ordering::Relaxed);
        }
    }

    /// Whether stopping was asked for.
    pub fn is_cancelled(&self) -> bool {
        self.0.as_ref().is_some_and(|flag| flag.load(Ordering::Relaxed))
    }
}

#[cfg(test)]
mod tests {
    use super::Cancel;

    #[test]
    fn clones_share_the_flag_and_never_stays_unset() {
        let c = Cancel::new();
        let held = c.clone();
        assert!(!held.is_cancelled());
        c.cancel();
        assert!(held.is_cancelled());
        let never = Cancel::never();
        never.cancel();
        assert!(!never.is_cancelled() && !Cancel::default().is_cancelled());
    }
}
