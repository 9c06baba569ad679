//! The pest parse tree to the syntax tree ([`crate::lang::ast`]), with spans that leave out
//! trailing comments, and the depth of the deepest expression.

use super::grammar::Rule;
use super::limits::MAX_DEPTH;
use crate::lang::ast::*;
use pest::iterators::Pair;

thread_local! {
    /// The expression of this parse nested deepest beyond [`MAX_DEPTH`]: its depth, and the
    /// place where it first went past the limit.
    static TOO_DEEP: std::cell::Cell<Option<(usize, Span)>> = const { std::cell::Cell::new(None) };
}

/// Forgets the too-deep expression of an earlier parse.
pub(super) fn reset_too_deep() {
    TOO_DEEP.with(|d| d.set(None));
}

/// The depth of the deepest expression beyond [`MAX_DEPTH`] since [`reset_too_deep`], and the
/// place where it first went past the limit.
pub(super) fn too_deep() -> Option<(usize, Span)> {
    TOO_DEEP.with(|d| d.get())
}

/// The span of a pair without the spaces and comments that pest takes in after a rule that
/// ends in an optional or repeated part (`kinetic k = 1 // note` ends at `1`).
pub(super) fn span_of(pair: &Pair<Rule>) -> Span {
    let s = pair.as_span();
    Span::new(s.start(), s.start() + content_len(pair.as_str()))
}

/// The length of `text` up to the end of its last character that is not a space or part of
/// a comment.
fn content_len(text: &str) -> usize {
    let b = text.as_bytes();
    if !text.contains("//") && !text.contains("/*") {
        return text.trim_end().len();
    }
    let mut end = 0;
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'/' if b.get(i + 1) == Some(&b'/') => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
            }
            b'/' if b.get(i + 1) == Some(&b'*') => {
                i += 2;
                while i < b.len() && !(b[i] == b'*' && b.get(i + 1) == Some(&b'/')) {
                    i += 1;
                }
                i += 2;
            }
            b'"' => {
                i += 1;
                while i < b.len() && b[i] != b'"' && b[i] != b'\n' {
                    i += 1;
                }
                if b.get(i) == Some(&b'"') {
                    i += 1;
                }
                end = i;
            }
            c if c.is_ascii_whitespace() => i += 1,
            _ => {
                i += 1;
                end = i;
            }
        }
    }
    // A multi-byte character's last byte counts as content; `end` is on a char boundary.
    end.min(b.len())
}

pub(super) fn first(pair: Pair<Rule>) -> Pair<Rule> {
    pair.into_inner()
        .next()
        .expect("grammar guarantees a child")
}

pub(super) fn ident(pair: Pair<Rule>) -> Ident {
    Ident {
        name: pair.as_str().to_string(),
        span: span_of(&pair),
    }
}

/// `name` or `name: "#rrggbb"` in `cell types`.
fn cell_type_decl(pair: Pair<Rule>) -> CellTypeDecl {
    let mut inner = pair.into_inner();
    let name = ident(inner.next().expect("grammar guarantees a name"));
    let colour = inner.next().map(|c| {
        let text = c.as_str();
        (text[1..text.len() - 1].to_string(), span_of(&c))
    });
    CellTypeDecl { name, colour }
}

/// The span of the leading keyword of an item: its first word.
fn head_span(pair: &Pair<Rule>) -> Span {
    let s = span_of(pair);
    let text = pair.as_str();
    let n = text
        .find(|c: char| !(c.is_alphanumeric() || c == '_'))
        .unwrap_or(text.len());
    Span::new(s.start, s.start + n)
}

pub(super) fn item(pair: Pair<Rule>) -> Item {
    let span = span_of(&pair);
    let head = head_span(&pair);
    let rule = pair.as_rule();
    let mut inner = pair.into_inner();
    let kind = match rule {
        Rule::param_decl => {
            let name = ident(inner.next().unwrap());
            ItemKind::Param {
                name,
                value: expr(inner.next().unwrap()),
            }
        }
        Rule::time_block => ItemKind::Time(inner.map(setting).collect()),
        Rule::domain_block => {
            let mut ranges = Vec::new();
            let mut settings = Vec::new();
            for p in inner {
                match p.as_rule() {
                    Rule::range_setting => {
                        let span = span_of(&p);
                        let mut i = p.into_inner();
                        ranges.push(RangeSetting {
                            key: ident(i.next().unwrap()),
                            lo: expr(i.next().unwrap()),
                            hi: expr(i.next().unwrap()),
                            span,
                        });
                    }
                    _ => settings.push(setting(p)),
                }
            }
            ItemKind::Domain { ranges, settings }
        }
        Rule::tissue_block => ItemKind::Tissue(inner.next().map(|p| {
            let span = span_of(&p);
            match p.as_rule() {
                Rule::tissue_load => {
                    let s = first(p);
                    let text = s.as_str();
                    TissueSource::Load {
                        path: text[1..text.len() - 1].to_string(),
                        span: span_of(&s),
                    }
                }
                Rule::tissue_none => TissueSource::None(span),
                _ => {
                    let mut i = p.into_inner();
                    let name = ident(i.next().unwrap());
                    let args = i.next().map(args).unwrap_or_default();
                    TissueSource::Generator(Call { name, args, span })
                }
            }
        })),
        Rule::types_block => ItemKind::CellTypes(inner.map(cell_type_decl).collect()),
        Rule::cells_block => ItemKind::Cells(inner.map(attr_def).collect()),
        Rule::kinetic_decl => {
            let name = ident(inner.next().unwrap());
            ItemKind::Kinetic {
                name,
                value: region_value(inner.next().unwrap()),
            }
        }
        Rule::species_decl => {
            let name = ident(inner.next().unwrap());
            let items = inner.map(species_item).collect();
            ItemKind::Species { name, items }
        }
        Rule::state_decl => {
            let name = ident(inner.next().unwrap());
            let items = inner.map(state_item).collect();
            ItemKind::State { name, items }
        }
        Rule::rules_block => ItemKind::Rules(inner.map(setting).collect()),
        Rule::contact_block => ItemKind::Contact(inner.map(setting).collect()),
        Rule::mechanics_block => ItemKind::Mechanics(inner.map(setting).collect()),
        Rule::numerics_block => ItemKind::Numerics(inner.map(setting).collect()),
        Rule::event_block => {
            let name = ident(inner.next().unwrap());
            let t = inner.next().unwrap();
            let trigger = match t.as_rule() {
                Rule::trigger_at => Trigger::At(expr(first(t))),
                _ => Trigger::When(expr(first(t))),
            };
            let actions = inner.map(action).collect();
            ItemKind::Event {
                name,
                trigger,
                actions,
            }
        }
        Rule::output_block => {
            let mut settings = Vec::new();
            let mut lists = Vec::new();
            for p in inner {
                if p.as_rule() == Rule::list_setting {
                    let span = span_of(&p);
                    let mut i = p.into_inner();
                    let key = ident(i.next().unwrap());
                    lists.push(ListSetting {
                        key,
                        items: i.map(ident).collect(),
                        span,
                    });
                } else {
                    settings.push(setting(p));
                }
            }
            ItemKind::Output { settings, lists }
        }
        Rule::stray => ItemKind::Unknown(ident(inner.next().unwrap())),
        r => unreachable!("unexpected top-level rule {r:?}"),
    };
    Item { kind, head, span }
}

/// A species' diffusivity, boundary or other setting.
fn species_item(p: Pair<Rule>) -> SpeciesItem {
    let span = span_of(&p);
    match p.as_rule() {
        Rule::diffusivity_item => SpeciesItem::Diffusivity(region_value(first(p)), span),
        Rule::boundary_item => {
            let mut i = p.into_inner();
            SpeciesItem::Boundary {
                side: ident(i.next().unwrap()),
                condition: call(i.next().unwrap()),
                span,
            }
        }
        _ => SpeciesItem::Setting(setting(p)),
    }
}

/// A state's setting or exchange.
fn state_item(p: Pair<Rule>) -> StateItem {
    let span = span_of(&p);
    match p.as_rule() {
        Rule::exchange_item => {
            let mut i = p.into_inner();
            StateItem::Exchange {
                species: ident(i.next().unwrap()),
                flux: expr(i.next().unwrap()),
                span,
            }
        }
        _ => StateItem::Setting(attr_def(p)),
    }
}

/// An event's action: `remove cells [where ...]`, `set name = value` or
/// `set cell.name = value`.
fn action(p: Pair<Rule>) -> Action {
    let span = span_of(&p);
    match p.as_rule() {
        Rule::remove_action => Action::Remove {
            condition: p.into_inner().next().map(expr),
            span,
        },
        _ => {
            let mut i = p.into_inner();
            let target = i.next().unwrap();
            let value = expr(i.next().unwrap());
            if target.as_rule() == Rule::cell_target {
                Action::SetState {
                    state: ident(first(target)),
                    value,
                    span,
                }
            } else {
                Action::Set {
                    param: ident(target),
                    value,
                    span,
                }
            }
        }
    }
}

fn setting(pair: Pair<Rule>) -> Setting {
    let span = span_of(&pair);
    let mut i = pair.into_inner();
    Setting {
        key: ident(i.next().unwrap()),
        value: expr(i.next().unwrap()),
        span,
    }
}

fn attr_def(pair: Pair<Rule>) -> AttrDef {
    let span = span_of(&pair);
    let mut i = pair.into_inner();
    let name = ident(i.next().unwrap());
    let v = i.next().unwrap();
    let value = match v.as_rule() {
        Rule::sampled => AttrValue::Sampled(call(first(v))),
        _ => AttrValue::Assigned(expr(first(v))),
    };
    AttrDef { name, value, span }
}

fn region_value(pair: Pair<Rule>) -> RegionValue {
    let span = span_of(&pair);
    match pair.as_rule() {
        Rule::assigned => RegionValue::Uniform(expr(first(pair))),
        _ => RegionValue::Regions(pair.into_inner().map(attr_def).collect(), span),
    }
}

fn call(pair: Pair<Rule>) -> Call {
    call_at(pair).0
}

/// A call and the depth of its deepest argument.
fn call_at(pair: Pair<Rule>) -> (Call, usize) {
    let span = span_of(&pair);
    let mut i = pair.into_inner();
    let name = ident(i.next().unwrap());
    let (args, depth) = i.next().map(args_at).unwrap_or_default();
    (Call { name, args, span }, depth)
}

fn args(pair: Pair<Rule>) -> Vec<Arg> {
    args_at(pair).0
}

fn args_at(pair: Pair<Rule>) -> (Vec<Arg>, usize) {
    let mut deepest = 0;
    let args = pair
        .into_inner()
        .map(|a| {
            let span = span_of(&a);
            let mut parts: Vec<Pair<Rule>> = a.into_inner().collect();
            let (value, depth) = expr_at(parts.pop().unwrap());
            deepest = deepest.max(depth);
            let name = parts.pop().map(ident);
            Arg { name, value, span }
        })
        .collect();
    (args, deepest)
}

fn expr(pair: Pair<Rule>) -> Expr {
    expr_at(pair).0
}

/// A node of the given depth. Beyond [`MAX_DEPTH`] the node is noted (with `at`, the operator
/// or word that added the level) and a number stands in for it, so that no tree deeper than
/// the limit is ever built: every later pass, dropping the tree included, walks it
/// recursively. The parse then fails with the note.
fn node(kind: ExprKind, span: Span, depth: usize, at: Span) -> (Expr, usize) {
    if depth <= MAX_DEPTH {
        return (Expr { kind, span }, depth);
    }
    drop(kind);
    TOO_DEEP.with(|d| {
        let first = d.get().map_or(at, |(_, s)| s);
        let deepest = d.get().map_or(depth, |(n, _)| n.max(depth));
        d.set(Some((deepest, first)));
    });
    (
        Expr {
            kind: ExprKind::Number(0.0),
            span,
        },
        depth,
    )
}

/// The offset in `text` of its first character that is not a space or part of a comment.
fn skip_layout(text: &str) -> usize {
    let mut rest = text;
    loop {
        let trimmed = rest.trim_start();
        if let Some(r) = trimmed.strip_prefix("//") {
            rest = r.find('\n').map_or("", |i| &r[i..]);
        } else if let Some(r) = trimmed.strip_prefix("/*") {
            rest = r.find("*/").map_or("", |i| &r[i + 2..]);
        } else {
            return text.len() - trimmed.len();
        }
    }
}

/// `-x`, `!x`: the operators in `ops` (outermost first) applied to `e`.
fn unary_ops(ops: &[Pair<Rule>], (mut e, mut depth): (Expr, usize)) -> (Expr, usize) {
    for op in ops.iter().rev() {
        let op_span = span_of(op);
        let op = if op.as_str() == "-" {
            UnOp::Neg
        } else {
            UnOp::Not
        };
        let span = op_span.to(e.span);
        (e, depth) = node(ExprKind::Unary(op, Box::new(e)), span, depth + 1, op_span);
    }
    (e, depth)
}

/// An expression and its depth (the longest chain of operators, calls and `if`s from its top
/// to a leaf), which later stages walk recursively.
fn expr_at(pair: Pair<Rule>) -> (Expr, usize) {
    let span = span_of(&pair);
    match pair.as_rule() {
        Rule::expr | Rule::expr_no_block | Rule::primary | Rule::block => expr_at(first(pair)),
        Rule::paren => {
            let (mut e, d) = expr_at(first(pair));
            e.span = span;
            (e, d)
        }
        Rule::if_expr => if_chain(pair),
        Rule::or_expr | Rule::and_expr | Rule::cmp_expr | Rule::add_expr | Rule::mul_expr => {
            let mut i = pair.into_inner();
            let (mut lhs, mut depth) = expr_at(i.next().unwrap());
            while let Some(op) = i.next() {
                let (rhs, d) = expr_at(i.next().unwrap());
                let at = span_of(&op);
                let op = binop(op.as_str());
                let span = lhs.span.to(rhs.span);
                let kind = ExprKind::Binary(op, Box::new(lhs), Box::new(rhs));
                (lhs, depth) = node(kind, span, 1 + depth.max(d), at);
            }
            (lhs, depth)
        }
        Rule::pow_expr => pow_chain(pair),
        Rule::unary_expr => {
            let parts: Vec<Pair<Rule>> = pair.into_inner().collect();
            let (ops, operand) = parts.split_at(parts.len() - 1);
            unary_ops(ops, expr_at(operand[0].clone()))
        }
        Rule::postfix_expr => {
            let mut i = pair.into_inner();
            let (mut e, mut depth) = expr_at(i.next().unwrap());
            for m in i {
                let field = ident(first(m));
                let (span, at) = (e.span.to(field.span), field.span);
                (e, depth) = node(ExprKind::Member(Box::new(e), field), span, depth + 1, at);
            }
            (e, depth)
        }
        Rule::call => {
            let (c, depth) = call_at(pair);
            let at = c.name.span;
            node(ExprKind::Call(c), span, 1 + depth, at)
        }
        Rule::ident => (
            Expr {
                kind: ExprKind::Name(ident(pair)),
                span,
            },
            1,
        ),
        Rule::number => (
            // The grammar only admits decimal literals, which Rust parses (overflow gives inf,
            // which the checker reports).
            Expr {
                kind: ExprKind::Number(pair.as_str().parse().unwrap_or(f64::INFINITY)),
                span,
            },
            1,
        ),
        r => unreachable!("unexpected expression rule {r:?}"),
    }
}

/// `if c0 { a0 } else if c1 { a1 } ... else { b }`, a flat list in the grammar, as nested
/// `if`s: each `else if` is an `if` (from its keyword to the end) in the `else` of the one
/// before.
fn if_chain(pair: Pair<Rule>) -> (Expr, usize) {
    let span = span_of(&pair);
    let text = pair.as_str();
    let base = pair.as_span().start();
    let parts: Vec<Pair<Rule>> = pair.into_inner().collect();
    let last = parts.len() - 1;
    let (mut acc, mut depth) = expr_at(parts[last].clone());
    for k in (0..last / 2).rev() {
        let start = if k == 0 {
            span.start
        } else {
            // After the block before: `else`, then this `if`.
            let gap = &text[parts[2 * k - 1].as_span().end() - base..];
            let at_else = skip_layout(gap) + "else".len();
            parts[2 * k - 1].as_span().end() + at_else + skip_layout(&gap[at_else..])
        };
        let (cond, a) = expr_at(parts[2 * k].clone());
        let (then, b) = expr_at(parts[2 * k + 1].clone());
        let kind = ExprKind::If(Box::new(cond), Box::new(then), Box::new(acc));
        let keyword = Span::new(start, start + 2);
        (acc, depth) = node(
            kind,
            Span::new(start, span.end),
            1 + a.max(b).max(depth),
            keyword,
        );
    }
    (acc, depth)
}

/// `a ^ -b ^ c`, a flat list in the grammar, grouped to the right: a ^ (-(b ^ c)). Each `^`'s
/// right side is its unary operators applied to the power of its operand and what follows.
fn pow_chain(pair: Pair<Rule>) -> (Expr, usize) {
    let span = span_of(&pair);
    let parts: Vec<Pair<Rule>> = pair.into_inner().collect();
    // Each `^` with the unary operators after it and its operand.
    let mut segments: Vec<(Span, &[Pair<Rule>], &Pair<Rule>)> = Vec::new();
    let mut i = 1;
    while i < parts.len() {
        let op = span_of(&parts[i]);
        let j = (i + 1..parts.len())
            .find(|&j| parts[j].as_rule() != Rule::unary_op)
            .unwrap_or(parts.len() - 1);
        segments.push((op, &parts[i + 1..j], &parts[j]));
        i = j + 1;
    }
    let mut right: Option<(Expr, usize)> = None;
    for k in (0..segments.len()).rev() {
        let (_, ops, operand) = segments[k];
        let (e, d) = expr_at(operand.clone());
        let power = match right.take() {
            None => (e, d),
            Some((rhs, rd)) => {
                let at = segments[k + 1].0;
                let span = e.span.to(rhs.span);
                let kind = ExprKind::Binary(BinOp::Pow, Box::new(e), Box::new(rhs));
                node(kind, span, 1 + d.max(rd), at)
            }
        };
        right = Some(unary_ops(ops, power));
    }
    let (base, a) = expr_at(parts[0].clone());
    match right {
        None => (base, a),
        Some((rhs, b)) => {
            let kind = ExprKind::Binary(BinOp::Pow, Box::new(base), Box::new(rhs));
            node(kind, span, 1 + a.max(b), segments[0].0)
        }
    }
}

fn binop(s: &str) -> BinOp {
    match s {
        "||" => BinOp::Or,
        "&&" => BinOp::And,
        "==" => BinOp::Eq,
        "!=" => BinOp::Ne,
        "<" => BinOp::Lt,
        "<=" => BinOp::Le,
        ">" => BinOp::Gt,
        ">=" => BinOp::Ge,
        "+" => BinOp::Add,
        "-" => BinOp::Sub,
        "*" => BinOp::Mul,
        "/" => BinOp::Div,
        _ => BinOp::Pow,
    }
}
