//! What compiles but is almost surely not what the user meant: a spec no trace
//! satisfies or every trace does, a `pred` no state satisfies or every state does
//! (where the realisability oracle can prove it). Warnings, not errors: the run goes
//! on and the exit status is unchanged; docs/language.md lists the codes.

use super::{may_hold, CompiledSpec, Literal};
use crate::logic::{Program, Spec};
use crate::syntax::Diagnostic;

/// The warnings of one compiled spec of `program`: the spec's own, then its preds'.
/// A caller compiling several specs of one file drops a pred's repeats by code and span.
pub fn warnings(program: &Program, spec: &Spec, compiled: &CompiledSpec) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    let a = &compiled.automaton;
    if a.accepting().next().is_none() {
        out.push(
            Diagnostic::warning("W0801", format!("no trace satisfies spec `{}`", spec.name), spec.span, "its automaton accepts nothing")
                .with_help("a plan for it cannot succeed; look for requirements that contradict each other (`X goal & WX false` asks for a second step and forbids one)"),
        );
    } else if is_universal(compiled) {
        out.push(
            Diagnostic::warning(
                "W0802",
                format!("every trace satisfies spec `{}`", spec.name),
                spec.span,
                "its automaton accepts everything",
            )
            .with_help("it constrains nothing: a plan is done at its first step; look for a disjunction with its own negation (`a | !a`)"),
        );
    }
    let dims = compiled.state.len();
    for name in &compiled.names {
        let Some(pred) = program.preds.iter().find(|p| p.name == name.name) else { continue };
        let literal = |&(i, positive): &(usize, bool)| Literal { var: i as u32, positive };
        let cube: Vec<Literal> = name.literals.iter().map(literal).collect();
        if !may_hold(&compiled.predicates, dims, &cube) {
            out.push(
                Diagnostic::warning("W0803", format!("no state satisfies pred `{}`", name.name), pred.span, "its regions do not meet")
                    .with_help("a spec that asks to reach it cannot be satisfied; check the bounds (a box's sides, a disk's radius)"),
            );
        } else if cube.iter().all(|&l| !may_hold(&compiled.predicates, dims, &[Literal { positive: !l.positive, ..l }]))
        {
            out.push(
                Diagnostic::warning(
                    "W0804",
                    format!("every state satisfies pred `{}`", name.name),
                    pred.span,
                    "it holds everywhere",
                )
                .with_help("it tells nothing about where the robot is; check the comparison's direction"),
            );
        }
    }
    out
}

/// One accepting state whose guard holds on every letter of the alphabet: minimal
/// automata of the universal language have exactly this shape, and minimisation modulo
/// the excluded letters writes that guard as `true`.
fn is_universal(compiled: &CompiledSpec) -> bool {
    let a = &compiled.automaton;
    a.num_states() == 1 && a.is_accepting(a.initial()) && a.transitions().iter().any(|(f, t, g)| f == t && g.is_true())
}

#[cfg(test)]
mod tests {
    use crate::automaton::CompileOptions;
    use crate::logic::CheckOptions;

    fn codes(src: &str) -> Vec<&'static str> {
        let (program, specs) = {
            let file = crate::syntax::parse(src, crate::syntax::Limits::default()).expect("the test spec parses");
            let program = crate::logic::check(&file, src, &CheckOptions::default()).expect("the test spec checks");
            let specs = crate::automaton::compile_program(&program, &CompileOptions::default())
                .expect("the test spec compiles");
            (program, specs)
        };
        program.specs.iter().zip(&specs).flat_map(|(s, c)| super::warnings(&program, s, c)).map(|d| d.code).collect()
    }

    #[test]
    fn each_warning_has_its_case() {
        let head = "state x, y\npred goal = x in [0.8, 1.2] & y in [0.8, 1.2]\n";
        assert_eq!(codes(&format!("{head}spec s = X goal & WX false")), ["W0801"]);
        assert_eq!(codes(&format!("{head}spec s = F goal & G !goal")), ["W0801"]);
        assert_eq!(codes(&format!("{head}spec s = goal | !goal")), ["W0802"]);
        // Over the realisable alphabet a region no state reaches empties what needs it.
        assert_eq!(
            codes(&format!("{head}pred nowhere = x in [0, 1] & x in [2, 3]\nspec s = F nowhere")),
            ["W0801", "W0803"]
        );
        assert_eq!(
            codes(&format!("{head}pred nowhere = x in [0, 1] & x in [2, 3]\nspec s = F goal & G !nowhere")),
            ["W0803"]
        );
        assert_eq!(
            codes(&format!("{head}pred anywhere = dist((x, y), (0, 0)) >= -1\nspec s = F goal & G anywhere")),
            ["W0804"]
        );
        assert!(codes(&format!("{head}spec s = F goal")).is_empty());
    }

    #[test]
    fn the_examples_raise_none() {
        for name in ["phi1", "phi2", "acc"] {
            let path = format!("{}/examples/{name}.spec", env!("CARGO_MANIFEST_DIR"));
            let source = std::fs::read_to_string(&path).expect("the example exists");
            assert!(codes(&source).is_empty(), "{name}: {:?}", codes(&source));
        }
    }
}
