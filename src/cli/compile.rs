//! `specc compile`: specs to automata, in the format asked for.

use std::path::Path;

use super::{load_program, report, Emit, Reported, SpecSource};
use crate::automaton::{export, CompileOptions, CompiledSpec};
use crate::logic::Program;

/// Picks the specs named on the command line, or all of them.
pub(crate) fn select<'a>(
    program: &'a Program,
    path: &Path,
    name: Option<&str>,
) -> Result<Vec<&'a crate::logic::Spec>, Reported> {
    crate::scenario::select(program, path, name).map_err(report)
}

/// Compiles one checked spec, reporting a limit as bad input at the spec's item in
/// `source`, so the message reads `FILE:LINE:COLUMN` like every other.
pub(crate) fn compile_one(
    source: &SpecSource<'_>,
    program: &Program,
    spec: &crate::logic::Spec,
    options: &CompileOptions,
) -> Result<CompiledSpec, Reported> {
    crate::scenario::compile_checked(source.name, source.text, program, spec, options).map_err(report)
}

/// Shows the compiled specs' warnings on stderr, each once (a pred that several specs
/// use is one warning).
pub(crate) fn warn(source: &SpecSource<'_>, program: &Program, specs: &[(&crate::logic::Spec, &CompiledSpec)]) {
    let mut seen = std::collections::HashSet::new();
    let fresh: Vec<crate::syntax::Diagnostic> = specs
        .iter()
        .flat_map(|(spec, compiled)| crate::automaton::warnings(program, spec, compiled))
        .filter(|d| seen.insert((d.code, d.primary.span)))
        .collect();
    if !fresh.is_empty() {
        crate::syntax::emit(source.name, source.text, &fresh);
    }
}

/// The output a `compile` writes longest, unless --max-output-bytes says otherwise.
pub(crate) const DEFAULT_MAX_OUTPUT_BYTES: usize = 1 << 28;

/// Where `compile` writes, in which format, and at most how much.
pub(crate) struct Output<'a> {
    pub path: Option<&'a Path>,
    pub emit: Option<Emit>,
    pub max_bytes: usize,
}

/// `floor`: `bytes` is a lower bound, known before the output is made.
fn too_long(path: &Path, bytes: usize, limit: usize, floor: bool) -> Result<(), Reported> {
    if bytes <= limit {
        return Ok(());
    }
    eprintln!(
        "error[E0702]: {}: the output would be {}{bytes} bytes, past the limit of {limit} (raise it with --max-output-bytes, or compile one spec with --spec)",
        path.display(),
        if floor { "at least " } else { "" }
    );
    Err(Reported)
}

pub(crate) fn run(
    path: &Path,
    spec: Option<&str>,
    check: crate::logic::CheckOptions,
    out: Output<'_>,
    options: &CompileOptions,
) -> Result<(), Reported> {
    let Output { path: output, emit, max_bytes } = out;
    // Writing over the spec would lose what the user wrote.
    if let Some(out) = output {
        let same = |a: &Path, b: &Path| matches!((a.canonicalize(), b.canonicalize()), (Ok(x), Ok(y)) if x == y);
        if same(path, out) {
            eprintln!("error: -o {} is the spec file itself; specc does not write over its input", out.display());
            return Err(Reported);
        }
    }
    let file = load_program(path, &check)?;
    let program = &file.program;
    let selected = select(program, path, spec)?;
    if selected.is_empty() {
        // Well formed, so not an error; but an empty output is rarely what was meant.
        eprintln!("warning: {} has no `spec` item: nothing to compile (docs/language.md)", path.display());
    }
    let compiled: Vec<CompiledSpec> =
        selected.iter().map(|s| compile_one(&file.source(), program, s, options)).collect::<Result<_, _>>()?;
    warn(&file.source(), program, &selected.iter().copied().zip(&compiled).collect::<Vec<_>>());
    let emit = emit.unwrap_or(match output {
        Some(p) if p.extension().is_some_and(|e| e == "json") => Emit::Json,
        _ => Emit::Text,
    });
    // Each product of a guard is written as at least its literals and two brackets,
    // two bytes apiece: a floor known before anything is generated.
    let floor: usize = compiled
        .iter()
        .flat_map(|c| {
            c.automaton.transitions().into_iter().map(|(_, _, g)| match g.cover() {
                Some(cover) => cover.iter().map(|cube| 2 * cube.len() + 2).sum::<usize>(),
                None => 2 * g.size(),
            })
        })
        .sum();
    too_long(path, floor, max_bytes, true)?;
    let text = match emit {
        Emit::Json => export::to_json_text(&compiled),
        Emit::Text => compiled.iter().map(export::to_text).collect::<Vec<_>>().join("\n"),
        Emit::Dot => compiled.iter().map(export::to_dot).collect::<Vec<_>>().join("\n"),
        Emit::Hoa => compiled.iter().map(export::to_hoa).collect::<Vec<_>>().join(""),
    };
    too_long(path, text.len(), max_bytes, false)?;
    match output {
        Some(p) => super::output::write_all(&[(p.to_path_buf(), text.into_bytes())], &[path]).map_err(|e| {
            eprintln!("error: {e}");
            Reported
        }),
        None => super::print_stdout(&text),
    }
}
