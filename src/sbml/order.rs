//! The evaluation order of a system's assignments.

use super::expr::{Expr, Var};
use super::system::{Assignment, Kind, OdeSystem};

/// Sorts `system.assignments` so that each comes after those it reads (depth first, in the
/// given order, so that the result is deterministic) and renumbers every `Var::Assigned`.
/// A cycle is returned as the ids along it, the first repeated last.
pub fn order_assignments(system: &mut OdeSystem) -> Result<(), Vec<String>> {
    let n = system.assignments.len();
    let reads: Vec<Vec<usize>> = system
        .assignments
        .iter()
        .map(|a| {
            let mut v = Vec::new();
            a.expr.for_each_var(&mut |var| {
                if let Var::Assigned(j) = var {
                    v.push(*j as usize);
                }
            });
            v
        })
        .collect();
    // Depth first, in document order, so that the order is deterministic.
    #[derive(Clone, Copy, PartialEq)]
    enum Mark {
        New,
        Open,
        Done,
    }
    let mut mark = vec![Mark::New; n];
    let mut order = Vec::with_capacity(n);
    for root in 0..n {
        let mut stack = vec![(root, 0usize)];
        while let Some(&mut (i, ref mut next)) = stack.last_mut() {
            if *next == 0 {
                match mark[i] {
                    Mark::Done => {
                        stack.pop();
                        continue;
                    }
                    Mark::Open => unreachable!("caught below"),
                    Mark::New => mark[i] = Mark::Open,
                }
            }
            if let Some(&j) = reads[i].get(*next) {
                *next += 1;
                match mark[j] {
                    Mark::Open => {
                        let start = stack.iter().position(|(k, _)| *k == j).unwrap();
                        let ids: Vec<&str> = stack[start..]
                            .iter()
                            .map(|(k, _)| system.assignments[*k].id.as_str())
                            .collect();
                        let mut ids = ids;
                        ids.push(system.assignments[j].id.as_str());
                        return Err(ids.into_iter().map(str::to_string).collect());
                    }
                    Mark::New => stack.push((j, 0)),
                    Mark::Done => {}
                }
            } else {
                mark[i] = Mark::Done;
                order.push(i);
                stack.pop();
            }
        }
    }
    let mut new_index = vec![0u32; n];
    for (new, &old) in order.iter().enumerate() {
        new_index[old] = new as u32;
    }
    let remap = |e: &Expr| -> Expr {
        e.try_map(&mut |v: &Var| {
            Ok::<_, ()>(Expr::Var(match *v {
                Var::Assigned(i) => Var::Assigned(new_index[i as usize]),
                other => other,
            }))
        })
        .expect("infallible")
    };
    let remap_var = |v: Var| match v {
        Var::Assigned(i) => Var::Assigned(new_index[i as usize]),
        other => other,
    };
    let mut old: Vec<Option<Assignment>> = std::mem::take(&mut system.assignments)
        .into_iter()
        .map(Some)
        .collect();
    system.assignments = order
        .iter()
        .map(|&i| {
            let mut a = old[i].take().expect("each once");
            a.expr = remap(&a.expr);
            a
        })
        .collect();
    for s in &mut system.states {
        s.rate = remap(&s.rate);
    }
    for symbol in system.symbols.values_mut() {
        symbol.var = remap_var(symbol.var);
        if let Kind::Species { compartment, .. } = &mut symbol.kind {
            *compartment = remap_var(*compartment);
        }
    }
    Ok(())
}
