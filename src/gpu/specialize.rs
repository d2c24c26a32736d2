//! Each pipeline's shader, specialised before the driver sees it: the pipeline constants
//! (`INTERP`, `LENS`, `DUAL`, `AA` ...) substituted, and the branches they decide cut away.
//!
//! The remap shader is one module for every route, lens, projection and sampler; a pipeline
//! picks its variant with pipeline constants, whose branches a compiler folds. lavapipe folds
//! them only after inlining every call, and its passes over the dead code cost nearly a second a
//! pipeline: `remap_buf` (four pixels an invocation, each with the dual and antialiased paths
//! inlined and unused) took 930 ms to build for a plain bilinear still, and 34 ms with those two
//! branches taken out of the source by hand (benches/NOTES.md, step 70). So the host does the
//! folding on the shader's IR: naga's own substitution of the constants, then every `if` whose
//! condition and every `switch` whose selector is now a constant replaced by the block that
//! runs, then naga's compaction, which drops the functions nothing calls any more.

use naga::{BinaryOperator, Block, Expression, Literal, Module, ShaderStage, Statement, SwitchValue, UnaryOperator};
use naga::valid::{Capabilities, ModuleInfo, ValidationFlags, Validator};

/// The remap shader parsed and validated once, to be specialised for each pipeline.
pub(super) struct Source {
    module: Module,
    info: ModuleInfo,
}

impl Source {
    pub(super) fn new(wgsl: &str) -> Result<Self, String> {
        let module = naga::front::wgsl::parse_str(wgsl).map_err(|e| e.emit_to_string(wgsl))?;
        let info = validator().validate(&module).map_err(|e| e.emit_to_string(wgsl))?;
        Ok(Self { module, info })
    }

    /// The module of entry point `entry` with `constants` (pipeline constants by name)
    /// substituted and the branches they decide cut away.
    pub(super) fn specialize(&self, entry: &str, constants: &[(&str, f64)]) -> Result<Module, String> {
        let mut values = naga::back::PipelineConstants::default();
        for (name, value) in constants {
            values.insert((*name).to_string(), *value);
        }
        let (module, _) = naga::back::pipeline_constants::process_overrides(&self.module, &self.info, Some((ShaderStage::Compute, entry)), &values)
            .map_err(|e| format!("pipeline constants of {entry}: {e}"))?;
        let mut module = module.into_owned();
        // Each function is taken out of the module while it is pruned (pruning reads the
        // module's constants), then put back.
        let handles: Vec<_> = module.functions.iter().map(|(h, _)| h).collect();
        for h in handles {
            let mut f = std::mem::take(&mut module.functions[h]);
            prune_function(&mut f, &module);
            module.functions[h] = f;
        }
        for i in 0..module.entry_points.len() {
            let mut f = std::mem::take(&mut module.entry_points[i].function);
            prune_function(&mut f, &module);
            module.entry_points[i].function = f;
        }
        naga::compact::compact(&mut module, naga::compact::KeepUnused::No);
        Ok(module)
    }
}

/// Prunes function `f`'s body. Its named expressions (`let` names, kept by compaction for
/// debuggers) go too: a name left on an expression of a block cut away would keep that
/// expression, and a call's result without its call is invalid.
fn prune_function(f: &mut naga::Function, module: &Module) {
    prune(&mut f.body, &f.expressions, module);
    f.named_expressions.clear();
}

fn validator() -> Validator {
    Validator::new(ValidationFlags::all(), Capabilities::all())
}

/// The value of expression `h` of a function (`exprs`) where it is a constant of `module`.
fn constant(h: naga::Handle<Expression>, exprs: &naga::Arena<Expression>, module: &Module) -> Option<Literal> {
    match &exprs[h] {
        Expression::Literal(l) => Some(*l),
        Expression::Constant(c) => match module.global_expressions[module.constants[*c].init] {
            Expression::Literal(l) => Some(l),
            _ => None,
        },
        _ => None,
    }
}

/// Whether the boolean expression `h` is known: a constant, or `&&`, `||` and `!` of ones that
/// decide it (`false && x` is false whatever `x` is).
fn known_bool(h: naga::Handle<Expression>, exprs: &naga::Arena<Expression>, module: &Module) -> Option<bool> {
    if let Some(Literal::Bool(b)) = constant(h, exprs, module) {
        return Some(b);
    }
    match exprs[h] {
        Expression::Unary { op: UnaryOperator::LogicalNot, expr } => known_bool(expr, exprs, module).map(|b| !b),
        Expression::Binary { op: BinaryOperator::LogicalAnd, left, right } => {
            match (known_bool(left, exprs, module), known_bool(right, exprs, module)) {
                (Some(false), _) | (_, Some(false)) => Some(false),
                (Some(true), Some(true)) => Some(true),
                _ => None,
            }
        }
        Expression::Binary { op: BinaryOperator::LogicalOr, left, right } => {
            match (known_bool(left, exprs, module), known_bool(right, exprs, module)) {
                (Some(true), _) | (_, Some(true)) => Some(true),
                (Some(false), Some(false)) => Some(false),
                _ => None,
            }
        }
        _ => None,
    }
}

/// Replaces, throughout `block`, each `if` whose condition is known by the block that runs, and
/// each `switch` whose selector is known by that selector's case alone (kept as a switch of one
/// default case, so that a `break` in it still leaves the switch).
fn prune(block: &mut Block, exprs: &naga::Arena<Expression>, module: &Module) {
    let old = std::mem::take(block);
    for (mut statement, span) in old.span_into_iter() {
        match &mut statement {
            Statement::If { condition, accept, reject } => match known_bool(*condition, exprs, module) {
                Some(taken) => {
                    let mut body = std::mem::take(if taken { accept } else { reject });
                    prune(&mut body, exprs, module);
                    block.push(Statement::Block(body), span);
                    continue;
                }
                None => {
                    prune(accept, exprs, module);
                    prune(reject, exprs, module);
                }
            },
            Statement::Switch { selector, cases } => {
                let value = match constant(*selector, exprs, module) {
                    Some(Literal::U32(v)) => Some(SwitchValue::U32(v)),
                    Some(Literal::I32(v)) => Some(SwitchValue::I32(v)),
                    _ => None,
                };
                if let Some(v) = value {
                    let at = cases.iter().position(|c| c.value == v).or_else(|| cases.iter().position(|c| c.value == SwitchValue::Default));
                    // A case that falls through into the next is left as it is.
                    if let Some(i) = at.filter(|&i| !cases[i].fall_through) {
                        let mut case = cases.swap_remove(i);
                        case.value = SwitchValue::Default;
                        cases.clear();
                        cases.push(case);
                    }
                }
                for c in cases.iter_mut() {
                    prune(&mut c.body, exprs, module);
                }
            }
            Statement::Block(b) => prune(b, exprs, module),
            Statement::Loop { body, continuing, .. } => {
                prune(body, exprs, module);
                prune(continuing, exprs, module);
            }
            _ => {}
        }
        block.push(statement, span);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ENTRIES: [&str; 10] = [
        "remap_u8", "remap_u16", "remap_plane8", "remap_plane16", "remap_buf", "remap_buf16", "remap_cached", "remap_cached_seam", "build_map", "source_positions",
    ];

    fn constants(bpp: u32, interp: u32, lens: u32, projection: u32, aa: bool, dual: bool, gain: bool) -> [(&'static str, f64); 7] {
        [
            ("BPP", f64::from(bpp)),
            ("INTERP", f64::from(interp)),
            ("LENS", f64::from(lens)),
            ("PROJECTION", f64::from(projection)),
            ("AA", f64::from(u8::from(aa))),
            ("DUAL", f64::from(u8::from(dual))),
            ("GAIN", f64::from(u8::from(gain))),
        ]
    }

    fn names(m: &Module) -> Vec<String> {
        m.functions.iter().filter_map(|(_, f)| f.name.clone()).collect()
    }

    /// Every entry point specialises into a valid module for every sampler with and without
    /// antialiasing and dual frames, every lens model and every projection (each varied with
    /// the others at their defaults, then drawn together).
    #[test]
    fn every_variant_specialises_into_a_valid_module() {
        let source = Source::new(crate::gpu::REMAP_WGSL).unwrap();
        let mut cases = Vec::new();
        for entry in ENTRIES {
            for bpp in [1, 2, 3, 4, 8] {
                for interp in 0..4 {
                    for (aa, dual, gain) in [(false, false, false), (true, false, false), (false, true, false), (true, true, true)] {
                        cases.push((entry, constants(bpp, interp, 0, 0, aa, dual, gain)));
                    }
                }
            }
            for lens in 0..7 {
                for projection in 0..5 {
                    cases.push((entry, constants(4, 1, lens, projection, false, lens % 2 == 1, false)));
                }
            }
        }
        // And 1500 combinations of all of them, drawn by a fixed linear congruential sequence.
        let mut state = 0x2545_f491_u64;
        let mut draw = |n: u64| {
            state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            (state >> 33) % n
        };
        for _ in 0..1500 {
            let entry = ENTRIES[draw(ENTRIES.len() as u64) as usize];
            let bpp = [1, 2, 3, 4, 8][draw(5) as usize];
            let c = constants(bpp, draw(4) as u32, draw(7) as u32, draw(5) as u32, draw(2) == 1, draw(2) == 1, draw(2) == 1);
            cases.push((entry, c));
        }
        for (entry, c) in cases {
            let m = source.specialize(entry, &c).unwrap_or_else(|e| panic!("{entry} {c:?}: {e}"));
            assert_eq!(m.entry_points.len(), 1, "{entry}");
            validator().validate(&m).unwrap_or_else(|e| panic!("{entry} {c:?}: {e:?}"));
        }
    }

    /// The branches the constants decide are gone: a plain buffer-route still has neither the
    /// dual frame's nor antialiasing's functions, nor a wide kernel's; each comes back with its
    /// constant, and a lens model's function only with its own `LENS`.
    #[test]
    fn decided_branches_are_cut_away() {
        let source = Source::new(crate::gpu::REMAP_WGSL).unwrap();
        let plain = names(&source.specialize("remap_buf", &constants(3, 1, 0, 0, false, false, false)).unwrap());
        for gone in ["dual_remap8", "aa_sample8", "kernel_sample8", "kannala_brandt_position", "ocam_position", "dual_source"] {
            assert!(!plain.iter().any(|n| n == gone), "{gone} is left in {plain:?}");
        }
        assert!(plain.iter().any(|n| n == "ideal_position"), "{plain:?}");
        let has = |c: [(&'static str, f64); 7], f: &str| names(&source.specialize("remap_buf", &c).unwrap()).iter().any(|n| n == f);
        assert!(has(constants(3, 1, 0, 0, false, true, false), "dual_remap8"));
        assert!(has(constants(3, 1, 0, 0, true, false, false), "aa_sample8"));
        assert!(has(constants(3, 2, 0, 0, false, false, false), "kernel_sample8"));
        assert!(has(constants(3, 1, 4, 0, false, false, false), "kannala_brandt_position"));
        assert!(!has(constants(3, 1, 4, 0, false, false, false), "ocam_position"));
    }
}
