//! Kernels: one per role (node reactions, cell rules, pair rules, initial conditions,
//! boundary values, event conditions), and the one calling convention (ABI) they all share.
//!
//! # ABI
//!
//! ```text
//! unsafe extern "C" fn kernel(inputs: *const Slot, outputs: *const SlotMut, n: usize)
//! ```
//!
//! The kernel evaluates its expressions for elements `i = 0 .. n`. Input `k` of element `i` is
//! read from `inputs[k].base + i * inputs[k].stride` (an `f64`; stride 0 broadcasts one value,
//! e.g. `t` or the `y` of a row), and output `j` is written to
//! `outputs[j].base + i * outputs[j].stride`. The inputs are [`Kernel::inputs`], in that order;
//! booleans (`inside`) are read as `0.0`/`1.0` and boolean results are written as `0.0`/`1.0`.
//! Only the computed outputs have slots: an output whose value is a constant is
//! [`Output::Const`], and a kernel whose outputs are all constant is never called.
//! A kernel reads and writes only the slots it names. The engine builds no slots itself: it
//! calls through [`super::call`], which takes slices and checks them once.

use crate::ir::expr::{Arena, Handle, Input, Ty};
use crate::ir::model::{Action, Boundary, CellMethod, CellValue, ModelIr, Side, Trigger};
use crate::lang::ast::Span;

/// An input array: base pointer and stride in elements.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct Slot {
    pub base: *const f64,
    pub stride: isize,
}

/// An output array: base pointer and stride in elements.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct SlotMut {
    pub base: *mut f64,
    pub stride: isize,
}

impl Slot {
    /// One value for every element.
    pub fn broadcast(v: &f64) -> Slot {
        Slot { base: v, stride: 0 }
    }
    pub fn array(v: &[f64]) -> Slot {
        Slot {
            base: v.as_ptr(),
            stride: 1,
        }
    }
}

impl SlotMut {
    pub fn array(v: &mut [f64]) -> SlotMut {
        SlotMut {
            base: v.as_mut_ptr(),
            stride: 1,
        }
    }
}

pub type KernelFn = unsafe extern "C" fn(inputs: *const Slot, outputs: *const SlotMut, n: usize);

/// What a kernel is for; each role is called by one part of the engine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Role {
    /// Per grid node: every species' reaction rate.
    Node,
    /// Per grid node at t = 0: every species' initial value.
    Initial,
    /// Per boundary node: Dirichlet values and Neumann derivatives.
    Boundary,
    /// Per cell: the rules, and the coefficients given as expressions of the cell.
    Cell,
    /// Per pair of cells in contact: adhesion and friction.
    Pair,
    /// Once per step: `when` conditions of events and the values they set.
    Event,
    /// Per cell: the `remove cells where` conditions of events and the values `set
    /// cell.NAME` gives.
    Remove,
    /// Per starting cell: the initial values of states given by expressions.
    StateInitial,
    /// Per cell: every state's net rate and every exchange's flux.
    Rates,
    /// Per cell: the derivatives of the rates and fluxes by the states and by `t` (for the
    /// Rosenbrock method).
    Jacobian,
}

impl Role {
    pub fn name(self) -> &'static str {
        match self {
            Role::Node => "node",
            Role::Initial => "initial",
            Role::Boundary => "boundary",
            Role::Cell => "cell",
            Role::Pair => "pair",
            Role::Event => "event",
            Role::Remove => "remove",
            Role::StateInitial => "state initial",
            Role::Rates => "rates",
            Role::Jacobian => "jacobian",
        }
    }
}

/// The expressions of one kernel, before compilation.
#[derive(Debug, Clone)]
pub struct KernelSpec {
    pub role: Role,
    /// (output name, root) in output order, e.g. ("c1", reaction of c1).
    pub outputs: Vec<(String, Handle)>,
    /// Where in the model the kernel's first expression is written (for error reports).
    pub span: Option<Span>,
}

/// One output of a kernel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Output {
    /// Folded: the engine uses the number and needs no call for it.
    Const(f64),
    /// Written to the output slot with this index.
    Slot(usize),
}

/// A kernel's interface: what it reads and what it produces.
#[derive(Debug, Clone)]
pub struct Kernel {
    pub role: Role,
    pub inputs: Vec<Input>,
    pub outputs: Vec<(String, Output)>,
    /// Roots of the computed outputs, in slot order.
    pub computed: Vec<Handle>,
}

impl Kernel {
    pub fn new(arena: &Arena, spec: &KernelSpec) -> Kernel {
        let mut outputs = Vec::new();
        let mut computed = Vec::new();
        for (name, h) in &spec.outputs {
            let out = match (arena.as_const(*h), arena.as_bool(*h)) {
                (Some(v), _) => Output::Const(v),
                (_, Some(b)) => Output::Const(f64::from(u8::from(b))),
                _ => {
                    computed.push(*h);
                    Output::Slot(computed.len() - 1)
                }
            };
            outputs.push((name.clone(), out));
        }
        Kernel {
            role: spec.role,
            inputs: arena.inputs(&computed),
            outputs,
            computed,
        }
    }

    /// Whether the engine needs to call it at all.
    pub fn needs_call(&self) -> bool {
        !self.computed.is_empty()
    }

    pub fn output(&self, name: &str) -> Option<Output> {
        self.outputs
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, o)| *o)
    }

    /// Panics unless there are `inputs` slots, one per input, and `outputs`, one per computed
    /// output.
    pub fn assert_slots(&self, inputs: usize, outputs: usize) {
        assert_eq!(inputs, self.inputs.len(), "one input slot per kernel input");
        assert_eq!(
            outputs,
            self.computed.len(),
            "one output slot per computed output"
        );
    }

    pub fn input_index(&self, input: Input) -> Option<usize> {
        self.inputs.iter().position(|&i| i == input)
    }
}

/// The kernels of a model, one spec per role that has expressions.
pub fn kernel_specs(ir: &ModelIr) -> Vec<KernelSpec> {
    let mut specs = Vec::new();
    let mut push = |role, outputs: Vec<(String, Handle)>| {
        if !outputs.is_empty() {
            specs.push(KernelSpec {
                role,
                outputs,
                span: None,
            });
        }
    };
    push(
        Role::Node,
        ir.species
            .iter()
            .map(|s| (s.name.clone(), s.reaction))
            .collect(),
    );
    push(
        Role::Initial,
        ir.species
            .iter()
            .map(|s| (s.name.clone(), s.initial))
            .collect(),
    );
    let mut boundary = Vec::new();
    for s in &ir.species {
        for (side, b) in Side::ALL.iter().zip(&s.boundaries) {
            match b {
                Boundary::ZeroFlux => {}
                Boundary::Dirichlet(h) | Boundary::Neumann(h) => {
                    boundary.push((format!("{}.{}", s.name, side.name()), *h));
                }
            }
        }
    }
    push(Role::Boundary, boundary);
    let mut cell = Vec::new();
    for (k, r) in &ir.cell_rules {
        match r.y {
            Some(y) => {
                cell.push((format!("{}.x", k.name()), r.x));
                cell.push((format!("{}.y", k.name()), y));
            }
            None => cell.push((k.name().to_string(), r.x)),
        }
    }
    for k in &ir.kinetics {
        if let CellValue::Expr(h) = k.inside {
            cell.push((k.name.clone(), h));
        }
    }
    for s in &ir.species {
        if let CellValue::Expr(h) = s.diffusivity.inside {
            cell.push((s.diffusivity.name.clone(), h));
        }
    }
    push(Role::Cell, cell);
    push(
        Role::Pair,
        ir.pair_rules
            .iter()
            .map(|(k, r)| (k.name().to_string(), r.x))
            .collect(),
    );
    let mut event = Vec::new();
    let mut remove = Vec::new();
    for e in &ir.events {
        if let Trigger::When(h) = e.trigger {
            event.push((format!("{}.when", e.name), h));
        }
        for (i, a) in e.actions.iter().enumerate() {
            match a {
                Action::Set { value, .. } => event.push((format!("{}.set{i}", e.name), *value)),
                Action::Remove(Some(h)) => remove.push((format!("{}.remove{i}", e.name), *h)),
                Action::Remove(None) => {}
                Action::SetState { value, .. } => {
                    remove.push((format!("{}.setstate{i}", e.name), *value))
                }
            }
        }
    }
    push(Role::Event, event);
    push(Role::Remove, remove);
    state_specs(ir, &mut push);
    for spec in &mut specs {
        spec.span = match spec.role {
            Role::Node | Role::Initial | Role::Boundary => ir
                .species
                .first()
                .map(|s| s.reaction_span.unwrap_or(s.span)),
            Role::Cell => ir.cell_rules.first().map(|r| r.1.span),
            Role::Pair => ir.pair_rules.first().map(|r| r.1.span),
            Role::Event | Role::Remove => ir.events.first().map(|e| e.span),
            Role::StateInitial | Role::Rates | Role::Jacobian => ir.states.first().map(|s| s.span),
        };
    }
    specs
}

/// The kernels of the cell states: initial values, rates and fluxes, and the Jacobian when
/// the stiff method needs it. Output names: `rate.X`, `flux.X.SPECIES`, `d.ROW.J` (row of
/// the net rates then the fluxes, column of a state) and `dt.ROW`.
fn state_specs(ir: &ModelIr, push: &mut impl FnMut(Role, Vec<(String, Handle)>)) {
    let initial = ir
        .states
        .iter()
        .filter_map(|s| match s.initial {
            CellValue::Expr(h) => Some((s.name.clone(), h)),
            CellValue::Sampled(_) => None,
        })
        .collect();
    push(Role::StateInitial, initial);
    let mut rates: Vec<(String, Handle)> = ir
        .states
        .iter()
        .map(|s| (format!("rate.{}", s.name), s.net_rate))
        .collect();
    for s in &ir.states {
        for e in &s.exchanges {
            let species = &ir.species[e.species as usize].name;
            rates.push((format!("flux.{}.{species}", s.name), e.flux));
        }
    }
    push(Role::Rates, rates);
    if ir.numerics.cell_method == CellMethod::Rosenbrock && !ir.states.is_empty() {
        let m = ir.states.len();
        let jac = &ir.cell_jacobian;
        let mut out = Vec::new();
        for (row, &dt) in jac.d_time.iter().enumerate() {
            for j in 0..m {
                out.push((format!("d.{row}.{j}"), jac.d_states[row * m + j]));
            }
            out.push((format!("dt.{row}"), dt));
        }
        push(Role::Jacobian, out);
    }
}

/// Runs a kernel through the interpreter with the kernel ABI (the `--no-jit` path and the
/// oracle for the compiled kernels).
pub struct Interpreted {
    pub kernel: Kernel,
    program: super::interp::Program,
    arena: Arena,
}

impl Interpreted {
    pub fn new(arena: &Arena, kernel: Kernel) -> Interpreted {
        let program = super::interp::Program::new(arena, &kernel.computed);
        Interpreted {
            kernel,
            program,
            arena: arena.clone(),
        }
    }

    /// # Safety
    /// The slots must be valid for `n` elements at their strides, as the ABI says.
    pub unsafe fn run(&self, inputs: &[Slot], outputs: &[SlotMut], n: usize) {
        self.kernel.assert_slots(inputs.len(), outputs.len());
        let mut scratch = Vec::new();
        let mut out = Vec::new();
        for i in 0..n {
            let env = |input: Input| {
                let k = self.kernel.input_index(input).expect("kernel input");
                // SAFETY: the caller guarantees the slots cover n elements.
                unsafe { *inputs[k].base.offset(i as isize * inputs[k].stride) }
            };
            self.program.eval(&self.arena, &env, &mut scratch, &mut out);
            for (j, v) in out.iter().enumerate() {
                // SAFETY: as above, for the output slots.
                unsafe { *outputs[j].base.offset(i as isize * outputs[j].stride) = v.f64() };
            }
        }
    }
}

/// The result type of each computed output.
pub fn output_types(arena: &Arena, kernel: &Kernel) -> Vec<Ty> {
    kernel.computed.iter().map(|&h| arena.ty(h)).collect()
}
