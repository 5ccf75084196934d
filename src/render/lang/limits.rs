//! What bounds an evaluation, so no .scad file can hang the evaluator, exhaust memory or
//! overflow a native stack. Where OpenSCAD 2021.01 has a limit we use its number; each limit
//! stops evaluation with an error naming file, line and column ([`super::ScadError::Limit`]).
//!
//! | limit | value | OpenSCAD 2021.01 |
//! |---|---|---|
//! | nested user function/module calls | [`MAX_CALL_DEPTH`] | "Recursion detected" (stack-size dependent) |
//! | iterations of one tail-recursive function | [`MAX_TAIL_ITERATIONS`] | the same (1,000,000) |
//! | elements of one `for` range | [`MAX_RANGE_ELEMENTS`] | the same: "Bad range parameter in for statement: too many elements" |
//! | elements of one list | [`MAX_LIST_ELEMENTS`] | none |
//! | loop iterations and calls of one evaluation | [`MAX_STEPS`] | none |
//! | primitives of one evaluation | [`MAX_PRIMITIVES`] | none |
//! | estimated vertices of all primitives | [`MAX_GEOMETRY_VERTICES`] | none |
//! | characters of one string built or echoed | [`MAX_TEXT_CHARS`] | none |
//! | nesting of geometry operations | [`MAX_GEOMETRY_NESTING`] | none |
//! | nesting of the source (brackets, blocks, operators) | [`MAX_SOURCE_NESTING`] | parser stack of 10,000 ("memory exhausted") |
//! | native stack used by the evaluator | [`StackGuard`] | none (OpenSCAD can crash) |

use std::cell::Cell;

/// Nested calls of user functions and modules before "Recursion detected".
pub const MAX_CALL_DEPTH: usize = 5000;
/// Iterations of one tail-recursive function (OpenSCAD 2021.01 stops at 1,000,000 too).
pub const MAX_TAIL_ITERATIONS: usize = 1_000_000;
/// Elements of one range a `for` iterates (OpenSCAD 2021.01 refuses 1,000,000 and more).
pub const MAX_RANGE_ELEMENTS: usize = 999_999;
/// Elements of one list (a 10-million point polyhedron is far beyond what can be printed).
pub const MAX_LIST_ELEMENTS: usize = 10_000_000;
/// Loop iterations and user calls of one evaluation together (about 12 s of evaluation on
/// one core of the development machine; the whole holder library needs about 10^5).
pub const MAX_STEPS: u64 = 10_000_000;
/// Primitives (cube, sphere, polyhedron, imported mesh, ...) of one evaluation.
pub const MAX_PRIMITIVES: usize = 200_000;
/// Estimated vertices of all primitives of one evaluation ($fn, slices and points included).
pub const MAX_GEOMETRY_VERTICES: u64 = 50_000_000;
/// Nesting of geometry operations (transforms, booleans) in the tree handed to the geometry
/// backend, which walks it recursively on ordinary thread stacks.
pub const MAX_GEOMETRY_NESTING: usize = 1000;
/// Nesting of the source the parser accepts: brackets, parentheses, blocks, unary operators,
/// `?:` and `let` chains together. Parsing at this depth fits in an 8 MiB stack (it runs on the evaluator's 512 MiB thread).
pub const MAX_SOURCE_NESTING: usize = 400;

/// Bytes of one source file read by `use` or `include` (or as the main file).
pub const MAX_SOURCE_BYTES: usize = 64 << 20;

/// Characters of one string built or printed (`str`, `echo`, ...).
pub const MAX_TEXT_CHARS: usize = 10_000_000;

/// Stack budget of the evaluation thread, leaving a margin below its real size.
pub const EVAL_STACK_BUDGET: usize = 448 << 20;
/// Budget assumed on a thread whose stack was never declared (smallest common default).
const UNKNOWN_THREAD_BUDGET: usize = 1 << 20;

thread_local! {
    static STACK_BASE: Cell<Option<(usize, usize)>> = const { Cell::new(None) };
}

fn here() -> usize {
    let marker = 0u8;
    std::hint::black_box(&marker) as *const u8 as usize
}

/// Watches the native stack of the current thread: [`StackGuard::declare`] at the thread's
/// start names how much of it recursion may use; [`StackGuard::exhausted`] is checked on every
/// recursive step of the evaluator.
pub struct StackGuard;

impl StackGuard {
    /// Declares that from here down the current thread may use `budget` bytes of stack.
    pub fn declare(budget: usize) {
        STACK_BASE.with(|b| b.set(Some((here(), budget))));
    }

    /// True when recursion went deeper than the declared budget (on a thread that declared
    /// none, a 1 MiB budget from the first check).
    pub fn exhausted() -> bool {
        let now = here();
        STACK_BASE.with(|b| {
            let (base, budget) = b.get().unwrap_or_else(|| {
                b.set(Some((now, UNKNOWN_THREAD_BUDGET)));
                (now, UNKNOWN_THREAD_BUDGET)
            });
            base.abs_diff(now) > budget
        })
    }
}

/// Running totals of one evaluation, checked against the limits above.
#[derive(Debug, Default)]
pub struct Budget {
    /// Loop iterations, comprehension elements and calls so far.
    pub steps: u64,
    /// Primitives built so far.
    pub primitives: usize,
    /// Estimated vertices of the primitives built so far.
    pub vertices: u64,
    /// Current nesting of geometry-producing instantiations.
    pub geometry_nesting: usize,
}
