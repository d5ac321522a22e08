//! `specc compile`: specs to automata, in the format asked for.

use std::path::Path;

use super::{emit as emit_diagnostics, load_program, Emit, Reported, SpecSource};
use crate::automaton::{compile_spec, export, CompileOptions, CompiledSpec};
use crate::logic::Program;
use crate::syntax::Diagnostic;

/// Picks the specs named on the command line, or all of them.
pub(crate) fn select<'a>(program: &'a Program, path: &Path, name: Option<&str>) -> Result<Vec<&'a crate::logic::Spec>, Reported> {
    match name {
        None => Ok(program.specs.iter().collect()),
        Some(n) => match program.spec(n) {
            Some(s) => Ok(vec![s]),
            None => {
                let names: Vec<&str> = program.specs.iter().map(|s| s.name.as_str()).collect();
                let hint = crate::syntax::closest(n, names.iter().copied()).map(|c| format!(" (did you mean `{c}`?)")).unwrap_or_default();
                eprintln!("error: {} has no spec `{n}`{hint}; its specs are: {}", path.display(), names.join(", "));
                Err(Reported)
            }
        },
    }
}

/// Compiles one checked spec, reporting a limit as bad input at the spec's item in
/// `source`, so the message reads `FILE:LINE:COLUMN` like every other.
pub(crate) fn compile_one(
    source: &SpecSource<'_>,
    program: &Program,
    spec: &crate::logic::Spec,
    options: &CompileOptions,
) -> Result<CompiledSpec, Reported> {
    compile_spec(program, spec, options).map_err(|e| {
        let diagnostic = Diagnostic::new("E0701", e.to_string(), spec.span, "the spec compiled here");
        emit_diagnostics(source.name, source.text, &[diagnostic]);
        Reported
    })
}

pub(crate) fn run(
    path: &Path,
    spec: Option<&str>,
    params: Vec<(String, f64)>,
    emit: Option<Emit>,
    output: Option<&Path>,
    options: &CompileOptions,
) -> Result<(), Reported> {
    // Writing over the spec would lose what the user wrote.
    if let Some(out) = output {
        let same = |a: &Path, b: &Path| matches!((a.canonicalize(), b.canonicalize()), (Ok(x), Ok(y)) if x == y);
        if same(path, out) {
            eprintln!("error: -o {} is the spec file itself; specc does not write over its input", out.display());
            return Err(Reported);
        }
    }
    let file = load_program(path, params)?;
    let program = &file.program;
    let selected = select(program, path, spec)?;
    let compiled: Vec<CompiledSpec> =
        selected.into_iter().map(|s| compile_one(&file.source(), program, s, options)).collect::<Result<_, _>>()?;
    let emit = emit.unwrap_or(match output {
        Some(p) if p.extension().is_some_and(|e| e == "json") => Emit::Json,
        _ => Emit::Text,
    });
    let text = match emit {
        Emit::Json => {
            let mut s = serde_json::to_string_pretty(&export::to_json(&compiled)).expect("JSON values always serialise");
            s.push('\n');
            s
        }
        Emit::Text => compiled.iter().map(export::to_text).collect::<Vec<_>>().join("\n"),
        Emit::Dot => compiled.iter().map(export::to_dot).collect::<Vec<_>>().join("\n"),
        Emit::Hoa => compiled.iter().map(export::to_hoa).collect::<Vec<_>>().join(""),
    };
    match output {
        Some(p) => std::fs::write(p, text).map_err(|e| {
            eprintln!("error: cannot write {}: {e}", p.display());
            Reported
        }),
        None => super::print_stdout(&text),
    }
}
