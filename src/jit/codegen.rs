//! Compiles kernels to native code with Cranelift, for the host CPU at optimisation level
//! "speed". Each kernel is one loop over its elements (see the ABI in [`super::kernel`]):
//! the per-slot pointers are loop variables bumped by their strides, and the body evaluates
//! the live IR nodes in arena order. Transcendental functions call the same Rust functions
//! as the interpreter ([`crate::ir::ops`]); the rest are single IEEE instructions, so compiled
//! and interpreted kernels agree bit for bit.

use super::kernel::{Kernel, KernelFn, KernelSpec, Slot, SlotMut};
use crate::ir::expr::{Arena, BinOp, Handle, Input, Node, Ty, UnOp};
use crate::ir::ops;
use cranelift_codegen::ir::condcodes::{FloatCC, IntCC};
use cranelift_codegen::ir::{AbiParam, InstBuilder, MemFlagsData, Signature, Value, types};
use cranelift_codegen::settings::{self, Configurable};
use cranelift_frontend::{FunctionBuilder, FunctionBuilderContext};
use cranelift_jit::{JITBuilder, JITModule};
use cranelift_module::{FuncId, Linkage, Module};
use std::collections::HashMap;
use std::time::{Duration, Instant};

/// A failure inside the code generator: a bug of ours, never the user's.
#[derive(Debug, Clone, thiserror::Error)]
#[error("internal compiler error in the {kernel} kernel: {message}")]
pub struct JitError {
    pub kernel: String,
    pub message: String,
}

/// The registered math functions: (symbol, pointer, number of f64 arguments).
fn math_symbols() -> [(&'static str, *const u8, usize); 7] {
    [
        ("pm_exp", ops::exp as *const u8, 1),
        ("pm_log", ops::log as *const u8, 1),
        ("pm_sin", ops::sin as *const u8, 1),
        ("pm_cos", ops::cos as *const u8, 1),
        ("pm_tanh", ops::tanh as *const u8, 1),
        ("pm_pow", ops::pow as *const u8, 2),
        ("pm_hill", ops::hill as *const u8, 3),
    ]
}

/// A compiled kernel: its interface and its entry point.
pub struct CompiledKernel {
    pub kernel: Kernel,
    func: Option<KernelFn>,
    pub compile_time: Duration,
}

impl CompiledKernel {
    /// Runs the kernel over `n` elements.
    ///
    /// # Safety
    /// Every slot must be valid for `n` elements at its stride, as the ABI says.
    pub unsafe fn run(&self, inputs: &[Slot], outputs: &[SlotMut], n: usize) {
        self.kernel.assert_slots(inputs.len(), outputs.len());
        if let Some(f) = self.func {
            // SAFETY: the function follows the ABI; the caller vouches for the slots.
            unsafe { f(inputs.as_ptr(), outputs.as_ptr(), n) }
        }
    }
}

/// All compiled kernels of one model, sharing one JIT module whose memory is released when
/// this is dropped.
pub struct Compiled {
    module: Option<JITModule>,
    pub kernels: Vec<CompiledKernel>,
    /// Time to link the module (after all kernels are compiled).
    pub finalize_time: Duration,
}

// SAFETY: after finalisation the module is only dropped, never used; the kernels are
// immutable machine code that reads and writes only the caller's slots.
unsafe impl Send for Compiled {}
unsafe impl Sync for Compiled {}

impl Drop for Compiled {
    fn drop(&mut self) {
        if let Some(m) = self.module.take() {
            self.kernels.clear();
            // SAFETY: the kernels (the only holders of code pointers) are gone.
            unsafe { m.free_memory() };
        }
    }
}

impl Compiled {
    pub fn kernel(&self, role: super::kernel::Role) -> Option<&CompiledKernel> {
        self.kernels.iter().find(|k| k.kernel.role == role)
    }
}

fn isa_error(kernel: &str, e: impl std::fmt::Display) -> JitError {
    JitError {
        kernel: kernel.to_string(),
        message: e.to_string(),
    }
}

/// Compiles every spec into one module.
pub fn compile(arena: &Arena, specs: &[KernelSpec]) -> Result<Compiled, JitError> {
    let mut flags = settings::builder();
    let set = |f: &mut settings::Builder, k: &str, v: &str| {
        f.set(k, v).map_err(|e| isa_error("setup", e))
    };
    set(&mut flags, "opt_level", "speed")?;
    set(&mut flags, "is_pic", "false")?;
    set(&mut flags, "use_colocated_libcalls", "false")?;
    set(&mut flags, "enable_verifier", "true")?;
    let isa = cranelift_native::builder()
        .map_err(|e| isa_error("setup", e))?
        .finish(settings::Flags::new(flags))
        .map_err(|e| isa_error("setup", e))?;
    let mut jb = JITBuilder::with_isa(isa, cranelift_module::default_libcall_names());
    for (name, ptr, _) in math_symbols() {
        jb.symbol(name, ptr);
    }
    let mut module = JITModule::new(jb);

    let mut math = HashMap::new();
    for (name, _, arity) in math_symbols() {
        let mut sig = module.make_signature();
        for _ in 0..arity {
            sig.params.push(AbiParam::new(types::F64));
        }
        sig.returns.push(AbiParam::new(types::F64));
        let id = module
            .declare_function(name, Linkage::Import, &sig)
            .map_err(|e| isa_error("setup", e))?;
        math.insert(name, id);
    }

    // Test hook: POLYMORPH_JIT_FAULT=<role> emits an ill-typed instruction into that kernel, so
    // that tests can see how a code generator bug reaches the user.
    let fault = std::env::var("POLYMORPH_JIT_FAULT").ok();
    let mut ctx = module.make_context();
    let mut fctx = FunctionBuilderContext::new();
    let mut pending = Vec::new();
    for (i, spec) in specs.iter().enumerate() {
        let kernel = Kernel::new(arena, spec);
        let name = spec.role.name();
        let start = Instant::now();
        let id = if kernel.needs_call() {
            let ptr = module.target_config().pointer_type();
            let mut sig = Signature::new(module.target_config().default_call_conv);
            sig.params
                .extend([AbiParam::new(ptr), AbiParam::new(ptr), AbiParam::new(ptr)]);
            let id = module
                .declare_function(&format!("pm_kernel_{i}_{name}"), Linkage::Local, &sig)
                .map_err(|e| isa_error(name, e))?;
            ctx.func.signature = sig;
            let inject = fault.as_deref() == Some(name);
            build(
                &mut module,
                &mut ctx.func,
                &mut fctx,
                arena,
                &kernel,
                &math,
                inject,
            );
            module.define_function(id, &mut ctx).map_err(|e| JitError {
                kernel: name.to_string(),
                message: match e {
                    cranelift_module::ModuleError::Compilation(c) => format!("{c}"),
                    other => format!("{other}"),
                },
            })?;
            module.clear_context(&mut ctx);
            Some(id)
        } else {
            None
        };
        pending.push((kernel, id, start.elapsed()));
    }
    let start = Instant::now();
    module
        .finalize_definitions()
        .map_err(|e| isa_error("link", e))?;
    let finalize_time = start.elapsed();
    let kernels = pending
        .into_iter()
        .map(|(kernel, id, compile_time)| CompiledKernel {
            kernel,
            func: id.map(|id| {
                let p = module.get_finalized_function(id);
                // SAFETY: the function was built with exactly the KernelFn signature.
                unsafe { std::mem::transmute::<*const u8, KernelFn>(p) }
            }),
            compile_time,
        })
        .collect();
    Ok(Compiled {
        module: Some(module),
        kernels,
        finalize_time,
    })
}

fn build(
    module: &mut JITModule,
    func: &mut cranelift_codegen::ir::Function,
    fctx: &mut FunctionBuilderContext,
    arena: &Arena,
    kernel: &Kernel,
    math: &HashMap<&'static str, FuncId>,
    inject_fault: bool,
) {
    let ptr = module.target_config().pointer_type();
    let mut b = FunctionBuilder::new(func, fctx);
    let mem = MemFlagsData::trusted();
    let entry = b.create_block();
    let body = b.create_block();
    let exit = b.create_block();
    b.append_block_params_for_function_params(entry);
    b.switch_to_block(entry);
    let (inp, outp, n) = {
        let p = b.block_params(entry);
        (p[0], p[1], p[2])
    };
    let ni = kernel.inputs.len();
    let no = kernel.computed.len();
    // Slot k is 16 bytes: base pointer, then stride in elements.
    let mut bases = Vec::with_capacity(ni + no);
    let mut steps = Vec::with_capacity(ni + no);
    for (table, count) in [(inp, ni), (outp, no)] {
        for k in 0..count {
            let off = (16 * k) as i32;
            bases.push(b.ins().load(ptr, mem, table, off));
            let stride = b.ins().load(ptr, mem, table, off + 8);
            steps.push(b.ins().ishl_imm_u(stride, 3));
        }
    }
    // The loop variables: the element index and one pointer per slot.
    b.append_block_param(body, ptr);
    for _ in 0..ni + no {
        b.append_block_param(body, ptr);
    }
    let zero = b.ins().iconst(ptr, 0);
    let mut args: Vec<cranelift_codegen::ir::BlockArg> = vec![zero.into()];
    args.extend(
        bases
            .iter()
            .map(|&v| cranelift_codegen::ir::BlockArg::from(v)),
    );
    let empty = b.ins().icmp_imm_u(IntCC::Equal, n, 0);
    b.ins().brif(empty, exit, &[], body, &args);

    b.switch_to_block(body);
    let params: Vec<Value> = b.block_params(body).to_vec();
    let i = params[0];
    let ptrs = &params[1..];
    let mut val: HashMap<Handle, Value> = HashMap::new();
    let mut frefs = HashMap::new();
    for h in arena.live(&kernel.computed) {
        let v = match arena.node(h) {
            Node::Const(bits) => b.ins().f64const(f64::from_bits(bits)),
            Node::Bool(x) => b.ins().iconst(types::I8, i64::from(x)),
            Node::Input(input) => {
                let k = kernel.input_index(input).expect("input listed");
                let x = b.ins().load(types::F64, mem, ptrs[k], 0);
                if input == Input::Inside {
                    let z = b.ins().f64const(0.0);
                    b.ins().fcmp(FloatCC::NotEqual, x, z)
                } else {
                    x
                }
            }
            Node::Unary(op, a) => {
                let x = val[&a];
                match op {
                    UnOp::Neg => b.ins().fneg(x),
                    UnOp::Not => b.ins().bxor_imm_u(x, 1),
                    UnOp::Abs => b.ins().fabs(x),
                    UnOp::Sqrt => b.ins().sqrt(x),
                    UnOp::Floor => b.ins().floor(x),
                    UnOp::BoolToF64 => {
                        let one = b.ins().f64const(1.0);
                        let zero = b.ins().f64const(0.0);
                        b.ins().select(x, one, zero)
                    }
                    UnOp::Exp | UnOp::Log | UnOp::Sin | UnOp::Cos | UnOp::Tanh => {
                        let sym = match op {
                            UnOp::Exp => "pm_exp",
                            UnOp::Log => "pm_log",
                            UnOp::Sin => "pm_sin",
                            UnOp::Cos => "pm_cos",
                            _ => "pm_tanh",
                        };
                        call(module, &mut b, math, &mut frefs, sym, &[x])
                    }
                }
            }
            Node::Binary(op, a, c) => {
                let (x, y) = (val[&a], val[&c]);
                let cmp = |b: &mut FunctionBuilder, cc| b.ins().fcmp(cc, x, y);
                match op {
                    BinOp::Add => b.ins().fadd(x, y),
                    BinOp::Sub => b.ins().fsub(x, y),
                    BinOp::Mul => b.ins().fmul(x, y),
                    BinOp::Div => b.ins().fdiv(x, y),
                    BinOp::Min => b.ins().fmin(x, y),
                    BinOp::Max => b.ins().fmax(x, y),
                    BinOp::Pow => call(module, &mut b, math, &mut frefs, "pm_pow", &[x, y]),
                    BinOp::Lt => cmp(&mut b, FloatCC::LessThan),
                    BinOp::Le => cmp(&mut b, FloatCC::LessThanOrEqual),
                    BinOp::Gt => cmp(&mut b, FloatCC::GreaterThan),
                    BinOp::Ge => cmp(&mut b, FloatCC::GreaterThanOrEqual),
                    BinOp::Eq => cmp(&mut b, FloatCC::Equal),
                    BinOp::Ne => cmp(&mut b, FloatCC::NotEqual),
                    BinOp::And => b.ins().band(x, y),
                    BinOp::Or => b.ins().bor(x, y),
                }
            }
            Node::Select(c, x, y) => b.ins().select(val[&c], val[&x], val[&y]),
            Node::Hill(x, k, m) => {
                let args = [val[&x], val[&k], val[&m]];
                call(module, &mut b, math, &mut frefs, "pm_hill", &args)
            }
        };
        val.insert(h, v);
    }
    for (j, &h) in kernel.computed.iter().enumerate() {
        let mut v = val[&h];
        if arena.ty(h) == Ty::Bool {
            let one = b.ins().f64const(1.0);
            let zero = b.ins().f64const(0.0);
            v = b.ins().select(v, one, zero);
        }
        b.ins().store(mem, v, ptrs[ni + j], 0);
    }
    if inject_fault {
        let x = b.ins().f64const(1.0);
        b.ins().iadd(i, x);
    }
    let next = b.ins().iadd_imm_u(i, 1);
    let mut args: Vec<cranelift_codegen::ir::BlockArg> = vec![next.into()];
    for (k, &p) in ptrs.iter().enumerate() {
        args.push(b.ins().iadd(p, steps[k]).into());
    }
    let more = b.ins().icmp(IntCC::UnsignedLessThan, next, n);
    b.ins().brif(more, body, &args, exit, &[]);

    b.switch_to_block(exit);
    b.ins().return_(&[]);
    b.seal_all_blocks();
    b.finalize(module.target_config());
}

fn call(
    module: &mut JITModule,
    b: &mut FunctionBuilder,
    math: &HashMap<&'static str, FuncId>,
    frefs: &mut HashMap<&'static str, cranelift_codegen::ir::FuncRef>,
    sym: &'static str,
    args: &[Value],
) -> Value {
    let fref = *frefs
        .entry(sym)
        .or_insert_with(|| module.declare_func_in_func(math[sym], b.func));
    let inst = b.ins().call(fref, args);
    b.inst_results(inst)[0]
}
