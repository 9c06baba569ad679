//! The pest parse tree to the syntax tree ([`crate::lang::ast`]), with spans that leave out
//! trailing comments, and the depth of the deepest expression.

use super::grammar::Rule;
use crate::lang::ast::*;
use pest::iterators::Pair;

thread_local! {
    /// The depth and span of the deepest expression built so far by this parse.
    static DEEPEST: std::cell::Cell<(usize, Span)> = std::cell::Cell::new((0, Span::new(0, 0)));
}

/// Forgets the deepest expression of an earlier parse.
pub(super) fn reset_deepest() {
    DEEPEST.with(|d| d.set((0, Span::new(0, 0))));
}

/// The depth and span of the deepest expression built since [`reset_deepest`].
pub(super) fn deepest() -> (usize, Span) {
    DEEPEST.with(|d| d.get())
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

/// An event's action: `remove cells [where ...]` or `set name = value`.
fn action(p: Pair<Rule>) -> Action {
    let span = span_of(&p);
    match p.as_rule() {
        Rule::remove_action => Action::Remove {
            condition: p.into_inner().next().map(expr),
            span,
        },
        _ => {
            let mut i = p.into_inner();
            Action::Set {
                param: ident(i.next().unwrap()),
                value: expr(i.next().unwrap()),
                span,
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
    let span = span_of(&pair);
    let mut i = pair.into_inner();
    let name = ident(i.next().unwrap());
    Call {
        name,
        args: i.next().map(args).unwrap_or_default(),
        span,
    }
}

fn args(pair: Pair<Rule>) -> Vec<Arg> {
    pair.into_inner()
        .map(|a| {
            let span = span_of(&a);
            let mut parts: Vec<Pair<Rule>> = a.into_inner().collect();
            let value = expr(parts.pop().unwrap());
            let name = parts.pop().map(ident);
            Arg { name, value, span }
        })
        .collect()
}

fn expr(pair: Pair<Rule>) -> Expr {
    let (e, depth) = expr_at(pair);
    DEEPEST.with(|d| {
        if depth > d.get().0 {
            d.set((depth, e.span));
        }
    });
    e
}

/// An expression and its depth (the longest chain of operators, calls and `if`s from its top
/// to a leaf), which later stages walk recursively.
fn expr_at(pair: Pair<Rule>) -> (Expr, usize) {
    let span = span_of(&pair);
    let node = |kind, span| Expr { kind, span };
    match pair.as_rule() {
        Rule::expr | Rule::expr_no_block | Rule::primary | Rule::block => expr_at(first(pair)),
        Rule::paren => {
            let (mut e, d) = expr_at(first(pair));
            e.span = span;
            (e, d)
        }
        Rule::if_expr => {
            let mut i = pair.into_inner();
            let (cond, a) = expr_at(i.next().unwrap());
            let (then, b) = expr_at(i.next().unwrap());
            let (other, c) = expr_at(i.next().unwrap());
            (
                node(
                    ExprKind::If(Box::new(cond), Box::new(then), Box::new(other)),
                    span,
                ),
                1 + a.max(b).max(c),
            )
        }
        Rule::or_expr | Rule::and_expr | Rule::cmp_expr | Rule::add_expr | Rule::mul_expr => {
            let mut i = pair.into_inner();
            let (mut lhs, mut depth) = expr_at(i.next().unwrap());
            while let Some(op) = i.next() {
                let (rhs, d) = expr_at(i.next().unwrap());
                let op = binop(op.as_str());
                let span = lhs.span.to(rhs.span);
                lhs = node(ExprKind::Binary(op, Box::new(lhs), Box::new(rhs)), span);
                depth = 1 + depth.max(d);
            }
            (lhs, depth)
        }
        Rule::pow_expr => {
            let mut i = pair.into_inner();
            let (base, a) = expr_at(i.next().unwrap());
            match (i.next(), i.next()) {
                (Some(_), Some(rhs)) => {
                    let (rhs, b) = expr_at(rhs);
                    (
                        node(
                            ExprKind::Binary(BinOp::Pow, Box::new(base), Box::new(rhs)),
                            span,
                        ),
                        1 + a.max(b),
                    )
                }
                _ => (base, a),
            }
        }
        Rule::unary_expr => {
            let parts: Vec<Pair<Rule>> = pair.into_inner().collect();
            let (ops, operand) = parts.split_at(parts.len() - 1);
            let (mut e, mut depth) = expr_at(operand[0].clone());
            for op in ops.iter().rev() {
                let op_span = span_of(op);
                let op = if op.as_str() == "-" {
                    UnOp::Neg
                } else {
                    UnOp::Not
                };
                e = Expr {
                    span: op_span.to(e.span),
                    kind: ExprKind::Unary(op, Box::new(e)),
                };
                depth += 1;
            }
            (e, depth)
        }
        Rule::postfix_expr => {
            let mut i = pair.into_inner();
            let (mut e, mut depth) = expr_at(i.next().unwrap());
            for m in i {
                let field = ident(first(m));
                let span = e.span.to(field.span);
                e = node(ExprKind::Member(Box::new(e), field), span);
                depth += 1;
            }
            (e, depth)
        }
        Rule::call => {
            // The arguments go through `expr`, which notes their depth in DEEPEST: collect
            // theirs alone, then keep the larger of theirs and what was there before.
            let before = DEEPEST.with(|d| d.replace((0, span)));
            let c = call(pair);
            let args = DEEPEST.with(|d| d.get());
            DEEPEST.with(|d| d.set(if before.0 >= args.0 { before } else { args }));
            (node(ExprKind::Call(c), span), 1 + args.0)
        }
        Rule::ident => (node(ExprKind::Name(ident(pair)), span), 1),
        Rule::number => (
            // The grammar only admits decimal literals, which Rust parses (overflow gives inf,
            // which the checker reports).
            node(
                ExprKind::Number(pair.as_str().parse().unwrap_or(f64::INFINITY)),
                span,
            ),
            1,
        ),
        r => unreachable!("unexpected expression rule {r:?}"),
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
