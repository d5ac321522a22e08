//! `--emit hoa` read back as what HOA says it is, a Büchi automaton over infinite
//! words, by a reader written here: a finite trace w must be accepted by specc's
//! automaton exactly when the lasso w (with `alive`) then `!alive` forever is
//! accepted by the HOA automaton (Spot's encoding of finite words).

use std::process::Command;

use specc::automaton::CompileOptions;
use specc::logic::CheckOptions;

/// A label: a Boolean expression over proposition numbers.
#[derive(Debug)]
enum Label {
    Const(bool),
    Ap(usize),
    Not(Box<Label>),
    And(Vec<Label>),
    Or(Vec<Label>),
}

impl Label {
    fn holds(&self, letter: &[bool]) -> bool {
        match self {
            Label::Const(b) => *b,
            Label::Ap(i) => letter[*i],
            Label::Not(l) => !l.holds(letter),
            Label::And(ls) => ls.iter().all(|l| l.holds(letter)),
            Label::Or(ls) => ls.iter().any(|l| l.holds(letter)),
        }
    }
}

struct Parser<'a> {
    text: &'a [u8],
    at: usize,
}

impl Parser<'_> {
    fn skip(&mut self) {
        while self.at < self.text.len() && self.text[self.at] == b' ' {
            self.at += 1;
        }
    }
    fn eat(&mut self, c: u8) -> bool {
        self.skip();
        if self.text.get(self.at) == Some(&c) {
            self.at += 1;
            true
        } else {
            false
        }
    }
    fn or(&mut self) -> Label {
        let mut parts = vec![self.and()];
        while self.eat(b'|') {
            parts.push(self.and());
        }
        if parts.len() == 1 {
            parts.pop().unwrap()
        } else {
            Label::Or(parts)
        }
    }
    fn and(&mut self) -> Label {
        let mut parts = vec![self.unary()];
        while self.eat(b'&') {
            parts.push(self.unary());
        }
        if parts.len() == 1 {
            parts.pop().unwrap()
        } else {
            Label::And(parts)
        }
    }
    fn unary(&mut self) -> Label {
        if self.eat(b'!') {
            return Label::Not(Box::new(self.unary()));
        }
        if self.eat(b'(') {
            let inner = self.or();
            assert!(self.eat(b')'), "a closing parenthesis at {}", self.at);
            return inner;
        }
        if self.eat(b't') {
            return Label::Const(true);
        }
        if self.eat(b'f') {
            return Label::Const(false);
        }
        self.skip();
        let start = self.at;
        while self.at < self.text.len() && self.text[self.at].is_ascii_digit() {
            self.at += 1;
        }
        let digits = std::str::from_utf8(&self.text[start..self.at]).unwrap();
        Label::Ap(digits.parse().unwrap_or_else(|_| panic!("a proposition number at {start}")))
    }
}

/// A deterministic state-based Büchi automaton as HOA gives it.
struct Buchi {
    start: usize,
    aps: usize,
    accepting: Vec<bool>,
    edges: Vec<Vec<(Label, usize)>>,
}

fn read(hoa: &str) -> Buchi {
    let (header, body) = hoa.split_once("--BODY--\n").expect("a body");
    let field = |name: &str| header.lines().find_map(|l| l.strip_prefix(name)).unwrap_or_else(|| panic!("{name}"));
    assert_eq!(field("Acceptance: "), "1 Inf(0)");
    let states: usize = field("States: ").parse().unwrap();
    let aps: usize = field("AP: ").split_whitespace().next().unwrap().parse().unwrap();
    let mut b = Buchi {
        start: field("Start: ").parse().unwrap(),
        aps,
        accepting: vec![false; states],
        edges: (0..states).map(|_| Vec::new()).collect(),
    };
    let mut current = 0;
    for line in body.lines().take_while(|l| *l != "--END--") {
        if let Some(rest) = line.strip_prefix("State: ") {
            let mut parts = rest.split_whitespace();
            current = parts.next().unwrap().parse().unwrap();
            b.accepting[current] = parts.next() == Some("{0}");
        } else {
            let (label, target) = line.trim().strip_prefix('[').unwrap().rsplit_once("] ").unwrap();
            let mut p = Parser { text: label.as_bytes(), at: 0 };
            let l = p.or();
            p.skip();
            assert_eq!(p.at, label.len(), "the whole label is read: {label}");
            b.edges[current].push((l, target.parse().unwrap()));
        }
    }
    b
}

impl Buchi {
    /// The one successor on `letter`, checked to be at most one (deterministic).
    fn next(&self, s: usize, letter: &[bool]) -> Option<usize> {
        let mut on: Vec<usize> = self.edges[s].iter().filter(|(l, _)| l.holds(letter)).map(|(_, t)| *t).collect();
        assert!(on.len() <= 1, "state {s} has {} successors on one letter", on.len());
        on.pop()
    }

    /// Whether the lasso `prefix` then `cycle` forever is accepted: the run's states
    /// along the cycle, from where they start repeating, meet the acceptance set.
    fn accepts_lasso(&self, prefix: &[Vec<bool>], cycle: &[bool]) -> bool {
        let mut s = self.start;
        for letter in prefix {
            match self.next(s, letter) {
                Some(t) => s = t,
                None => return false,
            }
        }
        let mut seen = vec![usize::MAX; self.accepting.len()];
        let mut order = Vec::new();
        loop {
            if seen[s] != usize::MAX {
                return order[seen[s]..].iter().any(|&q: &usize| self.accepting[q]);
            }
            seen[s] = order.len();
            order.push(s);
            match self.next(s, cycle) {
                Some(t) => s = t,
                None => return false,
            }
        }
    }
}

/// specc's own verdict on a word of letters: the run over the guards.
fn dfa_accepts(spec: &specc::automaton::CompiledSpec, word: &[Vec<bool>]) -> bool {
    let a = &spec.automaton;
    let mut s = a.initial();
    let transitions = a.transitions();
    for letter in word {
        let holds = |i: usize| letter[i];
        match transitions.iter().find(|(f, _, g)| *f == s && g.holds(&holds)) {
            Some((_, t, _)) => s = *t,
            None => return false,
        }
    }
    a.is_accepting(s)
}

#[test]
fn hoa_is_a_buchi_automaton_that_accepts_each_trace_followed_by_not_alive() {
    let sources = [
        ("phi1", std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/phi1.spec")).unwrap()),
        ("phi2", std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/phi2.spec")).unwrap()),
        ("ordered", "state a, b, c\nspec s = F (a > 0 & X (b > 0 U c > 0)) & G !(a > 0 & c > 0)\n".to_string()),
        ("clutter", std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/clutter30.spec")).unwrap()),
    ];
    let mut seed = 0x2545_f491_4f6c_dd1d_u64;
    let mut bit = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed & 1 == 1
    };
    for (name, source) in &sources {
        for alphabet in ["realisable", "independent"] {
            let options = CompileOptions { alphabet: alphabet.parse().unwrap(), ..CompileOptions::default() };
            let spec = specc::compile_str(source, &CheckOptions::default(), &options).unwrap().remove(0);
            let hoa = specc::automaton::export::to_hoa(&spec);
            let b = read(&hoa);
            let k = spec.predicates.len();
            assert_eq!(b.aps, k + 1, "{name}: the predicates and `alive`");
            let (mut yes, mut no) = (0, 0);
            // Letters outside the realisable alphabet are don't-cares, where two
            // guards may both hold: over it, letters come from sampled states.
            let n = spec.state.len();
            let mut letter = |realisable: bool| -> Vec<bool> {
                if !realisable {
                    return (0..k).map(|_| bit()).collect();
                }
                let x: Vec<f64> = (0..n)
                    .map(|_| {
                        let bits: u32 = (0..16).map(|b| u32::from(bit()) << b).sum();
                        -2.5 + 5.0 * f64::from(bits) / 65536.0
                    })
                    .collect();
                spec.predicates.iter().map(|p| p.mu.eval(&x) >= 0.0).collect()
            };
            for trial in 0..400 {
                let len = 1 + trial % 12;
                let word: Vec<Vec<bool>> = (0..len).map(|_| letter(alphabet == "realisable")).collect();
                let alive: Vec<Vec<bool>> = word.iter().map(|l| l.iter().copied().chain([true]).collect()).collect();
                // Once !alive, the other propositions say nothing: any letter will do.
                let dead: Vec<bool> = letter(false).into_iter().chain([false]).collect();
                let want = dfa_accepts(&spec, &word);
                assert_eq!(b.accepts_lasso(&alive, &dead), want, "{name} ({alphabet}), word {word:?}");
                if want {
                    yes += 1
                } else {
                    no += 1
                }
                // A word that is not alive for its whole finite part is no trace.
                if len > 1 {
                    let mut broken = alive.clone();
                    broken[0][k] = false;
                    assert!(!b.accepts_lasso(&broken, &dead), "{name}: !alive before the end");
                }
            }
            assert!(no > 0, "{name}: some words are rejected");
            if *name == "ordered" {
                assert!(yes > 0, "{name}: some words are accepted");
            }
        }
    }
}

/// `specc compile --emit hoa` writes the same text as the library.
#[test]
fn the_cli_writes_the_librarys_hoa() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/phi2.spec");
    let o = Command::new(env!("CARGO_BIN_EXE_specc")).args(["compile", path, "--emit", "hoa"]).output().unwrap();
    let source = std::fs::read_to_string(path).unwrap();
    let spec = specc::compile_str(&source, &CheckOptions::default(), &CompileOptions::default()).unwrap().remove(0);
    assert_eq!(String::from_utf8(o.stdout).unwrap(), specc::automaton::export::to_hoa(&spec));
}
