//! `--emit hoa` read back by a reader written here, as the header comment and
//! docs/compiled-format.md say to read it: HOA has no finite-word acceptance, so a
//! finite trace is accepted iff its run ends in a state of acceptance set 0. Every
//! letter of the alphabet must have at most one successor (the automaton is
//! deterministic), and the verdicts must be specc's on random words.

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

/// A deterministic automaton as HOA gives it, acceptance set 0 on its states.
struct Hoa {
    start: usize,
    aps: usize,
    accepting: Vec<bool>,
    edges: Vec<Vec<(Label, usize)>>,
}

fn read(hoa: &str) -> Hoa {
    let (header, body) = hoa.split_once("--BODY--\n").expect("a body");
    let field = |name: &str| header.lines().find_map(|l| l.strip_prefix(name)).unwrap_or_else(|| panic!("{name}"));
    assert_eq!(field("Acceptance: "), "1 Inf(0)");
    let states: usize = field("States: ").parse().unwrap();
    let aps: usize = field("AP: ").split_whitespace().next().unwrap().parse().unwrap();
    let mut b = Hoa {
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

impl Hoa {
    /// The one successor on `letter`, checked to be at most one (deterministic).
    fn next(&self, s: usize, letter: &[bool]) -> Option<usize> {
        let mut on: Vec<usize> = self.edges[s].iter().filter(|(l, _)| l.holds(letter)).map(|(_, t)| *t).collect();
        assert!(on.len() <= 1, "state {s} has {} successors on one letter", on.len());
        on.pop()
    }

    /// Whether the finite word is accepted: its run ends in acceptance set 0.
    fn accepts_finite(&self, word: &[Vec<bool>]) -> bool {
        let mut s = self.start;
        for letter in word {
            match self.next(s, letter) {
                Some(t) => s = t,
                None => return false,
            }
        }
        self.accepting[s]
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
fn hoa_read_as_a_finite_word_automaton_gives_specs_verdicts() {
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
            let b = read(&specc::automaton::export::to_hoa(&spec));
            let k = spec.predicates.len();
            assert_eq!(b.aps, k, "{name}: one proposition per predicate");
            // Letters outside the realisable alphabet are don't-cares, where two
            // guards may both hold: over it, letters come from sampled states.
            let n = spec.state.len();
            let mut letter = || -> Vec<bool> {
                if alphabet == "independent" {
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
            let (mut yes, mut no) = (0, 0);
            for trial in 0..400 {
                let word: Vec<Vec<bool>> = (0..1 + trial % 12).map(|_| letter()).collect();
                let want = dfa_accepts(&spec, &word);
                assert_eq!(b.accepts_finite(&word), want, "{name} ({alphabet}), word {word:?}");
                if want {
                    yes += 1
                } else {
                    no += 1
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
