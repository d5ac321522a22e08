//! The numberings the operator keeps apart. An automaton state (`StateId`) is not
//! where that state sits in a row of the recursion (`Row`); a gate of the guard
//! circuit (`GateId`) is not the column of its weight in a step's row of guard
//! weights (`GuardColumn`); a predicate's number is not, in general, the tape slot
//! that holds its value (`Slot`). Each is a `u32` underneath (`repr(transparent)`), so the hot
//! loops keep their layout and their code.

macro_rules! index_type {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        #[derive(Copy, Clone, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
        #[repr(transparent)]
        pub(crate) struct $name(u32);

        impl $name {
            /// The index `i`, which the operator's construction keeps below 2^32.
            #[inline]
            pub(crate) fn new(i: usize) -> $name {
                $name(u32::try_from(i).expect("operator indices are bounded by the automaton's u32 limits"))
            }

            /// The index, for slicing.
            #[inline(always)]
            pub(crate) fn index(self) -> usize {
                self.0 as usize
            }
        }
    };
}

index_type!(
    /// A place in a row u of the recursion: states in row order
    /// (`Recursion::position`), then the sums of source sets.
    Row
);
index_type!(
    /// A gate of the shared guard circuit, in topological order.
    GateId
);
index_type!(
    /// A column of a step's row of guard weights: the distinct gates that weigh
    /// transitions, in gate order.
    GuardColumn
);
index_type!(
    /// Where a literal of the circuit reads its predicate's value: a slot of the
    /// predicates' tape in the operator, the predicate's own number in the Boolean run
    /// of `FactoredRun`.
    Slot
);

impl Row {
    /// The place `k` after this one.
    #[inline]
    pub(crate) fn offset(self, k: usize) -> Row {
        Row::new(self.index() + k)
    }
}

/// A literal of the circuit: the predicate whose value is in `slot`, or its negation
/// (an automaton `Literal` names the predicate's number instead).
#[derive(Copy, Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub(crate) struct SlotLiteral {
    pub slot: Slot,
    pub positive: bool,
}
