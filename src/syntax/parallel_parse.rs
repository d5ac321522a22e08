//! Large files parsed in pieces on one thread per core. pest spends some 75 000
//! instructions on a typical line, so a 10 000-line file takes about a tenth of a
//! second on one core; its items, though, can be parsed independently once the file
//! is cut between them.
//!
//! A cut is the start of a line that begins with an item keyword (`state`, `param`,
//! `def`, `pred`, `spec`) and a space or tab. If every piece parses, the whole file
//! parses to the same items in the same order. In the piece before the cut, every
//! attempt pest makes at the cut meets the end of the input and fails; in the whole
//! file the same attempts meet the keyword, and they still fail, because no operator
//! and no continuation of an item (`,` after a state name, the formula run's
//! operators and `in`) begins with an item keyword, and no lookahead of the grammar
//! follows a newline. The one attempt that succeeds there is the next `item` of the
//! file's loop, which is where the next piece starts. A piece that ends inside an
//! item (after an operator, inside brackets or a block comment) fails to parse.
//!
//! Whenever any piece fails, the caller parses the whole file on one thread, so every
//! diagnostic is exactly the one-piece parse's. A property test below checks the
//! claim above at every cut of random files.

use super::ast::{Bound, Bounds, Expr, ExprKind, Item, TemporalBinary, TemporalPrefix};
use super::parser::items_of;
use super::Span;

/// Files shorter than this are parsed in one piece: a thread costs tens of
/// microseconds, which is what a few hundred lines take to parse.
const MIN_BYTES_TO_CUT: usize = 64 << 10;

/// More threads than this would each get too small a share to repay its start.
const MAX_THREADS: usize = 8;

const ITEM_KEYWORDS: [&str; 5] = ["state", "param", "def", "pred", "spec"];

/// A large file's items parsed in pieces on parallel threads and handed to `visit`
/// in source order, or None when the file is small, the machine has one core, or any
/// piece fails; the caller then parses the file in one piece, so errors are reported
/// as always. `visit` runs on this thread.
///
/// `lead` is what `visit` costs per item, as a fraction of what parsing it costs: this
/// thread parses the first piece, then visits every piece as it arrives while the
/// workers still parse, so its own piece is made shorter by all that visiting for all
/// threads to finish together (0 for equal shares). Freeing the visited items on
/// another thread was measured too: a quarter slower, as the allocator's arenas then
/// fight over the checker's allocations.
pub(super) fn parse_into<T>(
    source: &str,
    max_ast_depth: usize,
    lead: f64,
    start: &mut dyn FnMut() -> T,
    visit: &mut dyn FnMut(&mut T, Vec<Item>),
) -> Option<T> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    if source.len() < MIN_BYTES_TO_CUT || threads < 2 {
        return None;
    }
    let workers = threads.min(MAX_THREADS) - 1;
    let cuts = cuts(source, workers, SUBPIECES, lead);
    visit_at_cuts(source, &cuts, workers, max_ast_depth, start, visit)
}

/// Each worker's share is parsed in this many pieces, handed over one by one, so that
/// `visit` works through one while the worker parses the next and only the last
/// piece's visit is left when the parsing ends. Against one piece per worker: a median
/// of 0.95 the time for the generated 10 000-line file, 20 alternating runs on 2 cores.
const SUBPIECES: usize = 4;

/// Visits the pieces between `cuts`: the first parsed on this thread, the rest split
/// in order among `workers` threads (contiguous runs), each sending its pieces as it
/// finishes them.
fn visit_at_cuts<T>(
    source: &str,
    cuts: &[usize],
    workers: usize,
    max_ast_depth: usize,
    start: &mut dyn FnMut() -> T,
    visit: &mut dyn FnMut(&mut T, Vec<Item>),
) -> Option<T> {
    let bounds: Vec<(usize, usize)> = std::iter::once(0)
        .chain(cuts.iter().copied())
        .zip(cuts.iter().copied().chain(std::iter::once(source.len())))
        .collect();
    // Each thread also moves its piece's spans to the piece's place in the file.
    let parse_piece = move |(a, b): (usize, usize)| -> Option<Vec<Item>> {
        let mut items = items_of(&source[a..b], max_ast_depth).ok()?;
        let by = u32::try_from(a).ok()?;
        if by > 0 {
            items.iter_mut().for_each(|item| shift(item, by));
        }
        Some(items)
    };
    let rest = &bounds[1..];
    let per_worker = rest.len().div_ceil(workers.max(1)).max(1);
    std::thread::scope(|scope| {
        let workers: Vec<_> = rest
            .chunks(per_worker)
            .map(|run| {
                let (sender, receiver) = std::sync::mpsc::channel();
                let spawned = std::thread::Builder::new().spawn_scoped(scope, move || {
                    for &piece in run {
                        let items = parse_piece(piece);
                        let failed = items.is_none();
                        // The receiver is gone only when this thread's visit failed first.
                        if sender.send(items).is_err() || failed {
                            break;
                        }
                    }
                });
                (run.len(), receiver, spawned.ok())
            })
            .collect();
        let mut visit_all = || -> Option<T> {
            let mut value = start();
            visit(&mut value, parse_piece(bounds[0])?);
            for (count, receiver, spawned) in &workers {
                // A piece without its thread (none could be started, or it panicked
                // before sending) counts as failed: the caller parses the file again.
                spawned.as_ref()?;
                for _ in 0..*count {
                    visit(&mut value, receiver.recv().ok()??);
                }
            }
            Some(value)
        };
        let value = visit_all();
        // Joined here, so that a worker's panic is a failed piece, not the scope's panic.
        let panicked = workers.into_iter().any(|(_, _, spawned)| spawned.is_some_and(|h| h.join().is_err()));
        value.filter(|_| !panicked)
    })
}

/// Cut offsets, increasing, each the first cut (see the module documentation) after
/// its share of the file: the first piece for this thread, then `workers * subpieces`
/// equal ones. Fewer when the file has fewer cuts.
///
/// This thread parses its share s and visits everything, `lead` per unit parsed; each
/// worker parses (1 - s) / workers. They finish together when s + lead = (1 - s) /
/// workers; a share of at least a quarter of an equal one keeps this thread busy
/// while the first worker's piece is parsed, however costly the visits.
fn cuts(source: &str, workers: usize, subpieces: usize, lead: f64) -> Vec<usize> {
    let threads = (workers + 1) as f64;
    let first = ((1.0 - lead.max(0.0) * workers as f64) / threads).max(0.25 / threads);
    let rest = workers * subpieces.max(1);
    let mut cuts = Vec::new();
    let mut from = 0;
    for k in 0..rest {
        let share = first + (1.0 - first) * k as f64 / rest as f64;
        let target = ((source.len() as f64 * share) as usize).max(from);
        match next_cut(source, target) {
            Some(c) => {
                cuts.push(c);
                from = c + 1;
            }
            None => break,
        }
    }
    cuts
}

/// The first cut after `from` (`from` itself is never returned, even when it is one).
fn next_cut(source: &str, from: usize) -> Option<usize> {
    let bytes = source.as_bytes();
    let mut i = from;
    while i < bytes.len() {
        let newline = i + bytes[i..].iter().position(|&b| b == b'\n')?;
        let line = newline + 1;
        if starts_item(&bytes[line..]) {
            return Some(line);
        }
        i = line;
    }
    None
}

fn starts_item(line: &[u8]) -> bool {
    ITEM_KEYWORDS.iter().any(|k| line.starts_with(k.as_bytes()) && matches!(line.get(k.len()), Some(b' ' | b'\t')))
}

/// Moves every span of `item` (parsed from a piece) by `by` bytes, to the piece's
/// place in the file. Iterative: formulas may nest deeply.
fn shift(item: &mut Item, by: u32) {
    let move_span = |s: &mut Span| {
        s.start += by;
        s.end += by;
    };
    let body = match item {
        Item::State { names, span } => {
            move_span(span);
            names.iter_mut().for_each(|n| move_span(&mut n.span));
            return;
        }
        Item::Param { name, span, .. } => {
            move_span(span);
            move_span(&mut name.span);
            return;
        }
        Item::Def { name, body, span } | Item::Pred { name, body, span } | Item::Spec { name, body, span } => {
            move_span(span);
            move_span(&mut name.span);
            body
        }
    };
    let move_bound = |b: &mut Bound| move_span(&mut b.span);
    let move_bounds = |b: &mut Bounds| {
        move_span(&mut b.span);
        move_bound(&mut b.lo);
        move_bound(&mut b.hi);
    };
    let mut stack: Vec<&mut Expr> = vec![body];
    while let Some(e) = stack.pop() {
        move_span(&mut e.span);
        match &mut e.kind {
            ExprKind::Prefix(TemporalPrefix::NextN(b), _) => move_bound(b),
            ExprKind::Prefix(TemporalPrefix::Eventually(b) | TemporalPrefix::Always(b), _) => {
                b.iter_mut().for_each(move_bounds)
            }
            ExprKind::Prefix(TemporalPrefix::StrongAlways(b), _) => move_bounds(b),
            ExprKind::Binary(
                TemporalBinary::Until(b)
                | TemporalBinary::Release(b)
                | TemporalBinary::WeakUntil(b)
                | TemporalBinary::StrongRelease(b),
                ..,
            ) => b.iter_mut().for_each(move_bounds),
            _ => {}
        }
        e.for_each_child_mut(|child| stack.push(child));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pieces' items, all collected, as `parser::parse` takes them.
    fn parse_at_cuts(source: &str, cuts: &[usize], max_ast_depth: usize) -> Option<Vec<Item>> {
        let mut visit = |all: &mut Vec<Item>, mut items: Vec<Item>| all.append(&mut items);
        // Two workers, so that runs of pieces meet both threads and channels.
        visit_at_cuts(source, cuts, 2, max_ast_depth, &mut Vec::new, &mut visit)
    }

    fn depth() -> usize {
        crate::syntax::Limits::default().max_ast_depth
    }

    /// Lines that end items, lines that leave them open, and comments across lines.
    const LINES: [&str; 22] = [
        "state x, y",
        "pred a = x > 0 &",
        "spec s = F a",
        "spec t = G[0, 5] !a U",
        "spec u = (a |",
        "def d = dist((x, y), (0, 1)) - 2 * x",
        "/* spec v = a",
        "*/ spec w = a",
        "param r = -0.5",
        "def",
        "spec = 1",
        "pred b = x in [0, 1] // spec z = a",
        "spec v = F[0,r] b R a",
        "state z,",
        "spec\tq = X[2] a",
        "pred c = abs(x - r) < 0.1 -> y >= 0",
        "spec y = (a &",
        "spec k = b)",
        "pred m = x in [0,",
        "1]",
        "  & x > 1",
        "spec spec = a",
    ];

    proptest::proptest! {
        /// Whenever every piece parses, the pieces' items are the whole file's, spans
        /// included; and a file cut at every place it can be still parses the same.
        #[test]
        fn pieces_parse_as_the_whole_file(picks in proptest::collection::vec(0..LINES.len(), 1..16)) {
            let source: String = picks.iter().map(|&i| format!("{}\n", LINES[i])).collect();
            let whole = items_of(&source, depth()).ok();
            let every: Vec<usize> = std::iter::successors(next_cut(&source, 0), |&c| next_cut(&source, c)).collect();
            for c in &every {
                if let Some(items) = parse_at_cuts(&source, &[*c], depth()) {
                    proptest::prop_assert_eq!(Some(&items), whole.as_ref(), "cut at {}", c);
                }
            }
            if let Some(items) = parse_at_cuts(&source, &every, depth()) {
                proptest::prop_assert_eq!(Some(&items), whole.as_ref());
            }
        }
    }

    #[test]
    fn a_failing_piece_anywhere_fails_the_visit() {
        let good = "state x\n".to_string() + &"spec s = F x > 0\n".repeat(9);
        let every = |src: &str| std::iter::successors(next_cut(src, 0), |&c| next_cut(src, c)).collect::<Vec<usize>>();
        assert_eq!(parse_at_cuts(&good, &every(&good), depth()).map(|items| items.len()), Some(10));
        for broken in 1..10 {
            let mut lines: Vec<&str> = good.lines().collect();
            lines[broken] = "spec s = F x >";
            let source = lines.join("\n") + "\n";
            assert_eq!(parse_at_cuts(&source, &every(&source), depth()), None, "line {broken}");
        }
    }

    #[test]
    fn a_large_file_parses_in_pieces() {
        let line = "pred p = x in [0, 1] & y < 2 // a comment\nspec s = F[0, 5] (p U !p)\n";
        let source = format!("state x, y\n{}", line.repeat(MIN_BYTES_TO_CUT / line.len() + 1));
        let cuts = cuts(&source, 2, 3, 0.0);
        assert_eq!(cuts.len(), 6);
        let items = parse_at_cuts(&source, &cuts, depth()).expect("every piece parses");
        assert_eq!(Some(items), items_of(&source, depth()).ok());
    }

    #[test]
    fn a_lead_shortens_the_first_piece() {
        let source = "spec s = a\n".repeat(10_000);
        // Cuts fall on the first item line after the share (lines are 11 bytes).
        assert_eq!(cuts(&source, 1, 1, 0.0), [source.len() / 2 + 11]);
        // The first piece plus every visit (a tenth of the whole parse) takes as long as
        // the rest: s + 0.1 = 1 - s.
        let share = |c: usize| c as f64 / source.len() as f64;
        let first = share(cuts(&source, 1, 1, 0.1)[0]);
        assert!((first - 0.45).abs() < 1e-3, "{first}");
        // With two workers, s + 0.1 = (1 - s) / 2.
        let three = cuts(&source, 2, 1, 0.1);
        assert!((share(three[0]) - 0.8 / 3.0).abs() < 1e-3, "{three:?}");
        assert!((share(three[1]) - (1.0 + 0.8 / 3.0) / 2.0).abs() < 1e-3, "{three:?}");
        // Visits that cost more than all parsing leave this thread a quarter share.
        assert!((share(cuts(&source, 1, 1, 2.0)[0]) - 0.125).abs() < 1e-3);
        // A worker's share is split evenly into its pieces.
        let split = cuts(&source, 1, 4, 0.1);
        let sizes: Vec<usize> = split.windows(2).map(|w| w[1] - w[0]).chain([source.len() - split[3]]).collect();
        assert!(sizes.iter().all(|&n| n.abs_diff(sizes[0]) <= 22), "{split:?}");
    }

    #[test]
    fn cuts_fall_on_lines_that_start_items() {
        let src = "state x\npred a = x > 0 &\n  spec_b\nspec s = F a\n// spec t = x\nspec\tt = G a\n";
        let at = |c: usize| &src[c..c + 6];
        let all: Vec<usize> = std::iter::successors(next_cut(src, 0), |&c| next_cut(src, c)).collect();
        assert_eq!(all.iter().map(|&c| at(c)).collect::<Vec<_>>(), ["pred a", "spec s", "spec\tt"]);
        let half = all.iter().copied().find(|&c| c >= src.len() / 2);
        assert_eq!(cuts(src, 1, 1, 0.0), half.into_iter().collect::<Vec<_>>());
        assert!(cuts("state x", 3, 1, 0.0).is_empty());
    }
}
