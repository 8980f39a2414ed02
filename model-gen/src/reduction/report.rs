//! The PDE model of a `Derivation` as a Markdown report, to hold against a hand derivation.

use crate::algebra::expr::{Atom, Expr, Monomial, Point};
use crate::algebra::frames::Comps;
use crate::mechanics::kane::EqKind;
use crate::mechanics::model::{Model, SymKind};
use crate::print::latex::{atom_latex, expr_latex, latex_name, term_latex, vector_latex};
use crate::print::spec::hi_name;
use crate::reduction::derivation::Derivation;
use std::fmt::Write;

fn eq_name_latex(model: &Model, a: &Atom) -> String {
    atom_latex(model, a)
}

fn order_str(o: i32) -> String {
    format!("\\epsilon^{{{o}}}")
}

/// The terms of an expression as a Markdown table: term, order, effects.
fn term_table(out: &mut String, model: &Model, e: &Expr, eq: Option<&Atom>) {
    if e.is_zero() {
        out.push_str("\n$0$\n\n");
        return;
    }
    out.push_str("\n| term | order | effects |\n|---|---|---|\n");
    for (m, c) in &e.terms {
        let eff = crate::reduction::effects::effects_of(model, m, eq);
        let effs: Vec<&str> = eff.iter().map(|s| model.name(*s)).collect();
        let _ = writeln!(
            out,
            "| ${}$ | ${}$ | {} |",
            term_latex(model, m, c, true),
            order_str(model.monomial_order(m)),
            effs.join(", ")
        );
    }
    out.push('\n');
}

/// The order table under a displayed force or elimination (nothing under a zero).
fn orders(out: &mut String, model: &Model, e: &Expr, eq: Option<&Atom>) {
    if !e.is_zero() {
        term_table(out, model, e, eq);
    }
}

/// The order table of a vector's shown terms, component by component.
fn vector_orders(out: &mut String, model: &Model, v: &Comps, frame: usize) {
    let axis = latex_name(&model.frames.list[frame].name.replace('@', "_"));
    out.push_str("| component | term | order |\n|---|---|---|\n");
    for (i, e) in v.iter().enumerate() {
        for (m, c) in &e.terms {
            let _ = writeln!(
                out,
                "| $\\mathbf{{{axis}}}_{}$ | ${}$ | ${}$ |",
                i + 1,
                term_latex(model, m, c, true),
                order_str(model.monomial_order(m))
            );
        }
    }
    out.push('\n');
}

fn display(out: &mut String, lhs: &str, e: &str) {
    let _ = writeln!(out, "$$\n{lhs} = {e}\n$$\n");
}

/// The PDE model as Markdown with LaTeX math.
/// The Markdown report: header, then one section per step of the derivation, in the
/// order a hand derivation goes (symbols, frames, kinematics, partial velocities, forces,
/// eliminations, the final equations, boundary conditions, the audit).
pub fn markdown(dv: &Derivation) -> String {
    let m = &dv.model;
    let mut o = String::new();
    let _ = writeln!(o, "# Equations of `{}`\n", m.name);
    let _ = writeln!(
        o,
        "Derived by Kane's method from the spec. Orders of magnitude are powers of \
         $\\epsilon = {}$; a table under each vector, force, elimination and equation gives \
         every term's order. Time derivatives shift the order by \
         {}, space derivatives by {}.\n",
        m.epsilon, m.time_shift, m.space_shift
    );
    symbols(&mut o, dv);
    frames(&mut o, dv);
    kinematics(&mut o, dv);
    partial_velocities(&mut o, dv);
    generalized_forces(&mut o, dv);
    eliminations(&mut o, dv);
    final_equations(&mut o, dv);
    boundary_conditions(&mut o, dv);
    audit(&mut o, dv);
    o
}

fn symbols(o: &mut String, dv: &Derivation) {
    let m = &dv.model;
    o.push_str("## 1. Symbols and orders\n\n| symbol | kind | order | default | meaning |\n|---|---|---|---|---|\n");
    for s in &m.symbols {
        let (kind, val) = match &s.kind {
            SymKind::Parameter { value } => (
                "parameter",
                format!("{}", crate::algebra::expr::coef_f64(value)),
            ),
            SymKind::Input => ("input", String::new()),
            SymKind::Coordinate => ("coordinate", String::new()),
            SymKind::DomainVar => ("domain", String::new()),
            SymKind::SectionVar => ("section", String::new()),
            SymKind::Field { .. } => ("field", String::new()),
            SymKind::DerivedField { def } => ("derived field", format!("${}$", expr_latex(m, def))),
            SymKind::Effect => continue,
        };
        let _ = writeln!(
            o,
            "| ${}$ | {kind} | ${}$ | {val} | {} |",
            latex_name(&s.name),
            order_str(s.order),
            s.doc.clone().unwrap_or_default()
        );
    }
    if !m.overrides.is_empty() {
        o.push_str("\nExplicit order overrides:\n\n");
        for ov in &m.overrides {
            let _ = writeln!(
                o,
                "- ${}$: ${}$ ({})",
                atom_latex(m, &ov.atom),
                order_str(ov.order),
                ov.reason
            );
        }
    }
}

fn frames(o: &mut String, dv: &Derivation) {
    let m = &dv.model;
    o.push_str("\n## 2. Frames\n\n");
    for f in &m.frames.list {
        match f.parent {
            None => {
                let _ = writeln!(o, "- ${}$: inertial", latex_name(&f.name));
            }
            Some(p) => {
                let rots: Vec<String> = f
                    .rotations
                    .iter()
                    .map(|(ax, a)| format!("${}$ about axis {}", expr_latex(m, a), ax + 1))
                    .collect();
                let _ = writeln!(
                    o,
                    "- ${}$: ${}$ turned by {}; angular velocity relative to ${}$: ${}$",
                    latex_name(&f.name.replace('@', "_")),
                    latex_name(&m.frames.list[p].name),
                    rots.join(" then "),
                    latex_name(&m.frames.list[p].name),
                    vector_latex(m, &f.omega_rel, p)
                );
            }
        }
    }
}

fn kinematics(o: &mut String, dv: &Derivation) {
    let m = &dv.model;
    o.push_str(
        "\n## 3. Kinematics (derived)\n\nLeading terms shown (small angles to first order).\n\n",
    );
    let pr = crate::reduction::prune::Pruner::new(m);
    let show = |c: &Comps| -> Comps {
        let mut scratch = crate::reduction::prune::Audit::default();
        let lead = pr.leading(&[&c[0], &c[1], &c[2]]).unwrap_or(0);
        crate::algebra::frames::map3(c, |e| {
            let x = pr.expand_small(e, lead + 5);
            pr.prune(
                &x,
                lead,
                5,
                &crate::mechanics::model::TargetIR::Kinematics,
                "",
                &mut scratch,
            )
        })
    };
    for (bi, b) in m.bodies.iter().enumerate() {
        let k = &dv.kinematics.bodies[bi];
        let _ = writeln!(o, "**{}**\n", b.name);
        let mut shown = vec![
            ("{}^R\\boldsymbol{\\omega}", show(&k.omega), k.ang_frame),
            ("{}^R\\mathbf{v}", show(&k.vel), k.lin_frame),
            ("{}^R\\mathbf{a}", show(&k.acc), k.lin_frame),
        ];
        if let Some(s) = &k.beam {
            shown.push(("{}^R\\mathbf{a}^{dm}", show(&s.dm_acc), k.lin_frame));
        }
        for (lhs, v, frame) in shown {
            display(o, lhs, &vector_latex(m, &v, frame));
            vector_orders(o, m, &v, frame);
        }
    }
}

fn partial_velocities(o: &mut String, dv: &Derivation) {
    let m = &dv.model;
    o.push_str("\n## 4. Partial velocities (derived, checked against the spec's table)\n\n| coordinate | body | ω_r | v_r |\n|---|---|---|---|\n");
    let mut rows: Vec<(String, String, String, String)> = Vec::new();
    for p in &dv.partials {
        let key = (atom_latex(m, &p.coord), m.bodies[p.body].name.clone());
        let val = vector_latex(m, &p.value, p.frame);
        match rows.iter_mut().find(|r| r.0 == key.0 && r.1 == key.1) {
            Some(r) => {
                if p.angular {
                    r.2 = val
                } else {
                    r.3 = val
                }
            }
            None => {
                let (w, v) = if p.angular {
                    (val, String::new())
                } else {
                    (String::new(), val)
                };
                rows.push((key.0, key.1, w, v));
            }
        }
    }
    for r in rows {
        let f = |s: &str| {
            if s == "0" || s.is_empty() {
                "—".to_string()
            } else {
                format!("${s}$")
            }
        };
        let _ = writeln!(o, "| ${}$ | {} | {} | {} |", r.0, r.1, f(&r.2), f(&r.3));
    }
}

fn generalized_forces(o: &mut String, dv: &Derivation) {
    let m = &dv.model;
    o.push_str("\n## 5. Generalized inertia forces\n\nPer coordinate, pruned with the equation's rule; ODE coordinates integrate over the continuum.\n\n");
    for e in &dv.equations {
        let lhs = match e.kind {
            EqKind::Field => format!("dF^*_{{{}}}", eq_name_latex(m, &e.coord)),
            _ => format!("F^*_{{{}}}", eq_name_latex(m, &e.coord)),
        };
        display(o, &lhs, &expr_latex(m, &e.inertia_total));
        orders(o, m, &e.inertia_total, Some(&e.coord));
    }
    o.push_str("\n## 6. Generalized active forces\n\nFor ODE coordinates, per body in strong form (internal resultants acting on every section and reactions on the end bodies), then the total with the resultants integrated by parts.\n\n");
    for e in &dv.equations {
        let n = eq_name_latex(m, &e.coord);
        let eq = Some(&e.coord);
        match e.kind {
            EqKind::Ode => {
                for p in &e.active {
                    display(
                        o,
                        &format!("(F_{{{n}}})_{{\\mathrm{{{}}}}}", p.body),
                        &expr_latex(m, &p.expr),
                    );
                    orders(o, m, &p.expr, eq);
                }
                display(o, &format!("F_{{{n}}}"), &expr_latex(m, &e.active_total));
            }
            EqKind::Field => display(o, &format!("dF_{{{n}}}"), &expr_latex(m, &e.active_total)),
            EqKind::Boundary => display(o, &format!("F_{{{n}}}"), &expr_latex(m, &e.active_total)),
        }
        orders(o, m, &e.active_total, eq);
    }
}

fn eliminations(o: &mut String, dv: &Derivation) {
    let m = &dv.model;
    if !dv.eliminations.is_empty() {
        o.push_str("\n## 7. Eliminations\n\n");
        for el in &dv.eliminations {
            let u = latex_name(m.name(el.unknown));
            let f = latex_name(m.name(el.field));
            let _ = writeln!(
                o,
                "`solve {} for {}`{}\n",
                m.name(el.field),
                m.name(el.unknown),
                el.reason
                    .as_ref()
                    .map(|r| format!(": {r}"))
                    .unwrap_or_default()
            );
            display(o, &format!("{u}'"), &expr_latex(m, &el.derivative));
            orders(o, m, &el.derivative, None);
            display(
                o,
                &format!("{{{u}}}_{{{}}}", hi_name(m, el.unknown)),
                &expr_latex(m, &el.at_tip),
            );
            orders(o, m, &el.at_tip, None);
            display(o, &format!("{u}(x)"), &expr_latex(m, &el.unknown_expr));
            term_table(o, m, &el.unknown_expr, None);
            display(o, &format!("{f}(x)"), &expr_latex(m, &el.field_expr));
            orders(o, m, &el.field_expr, None);
        }
    }
}

fn final_equations(o: &mut String, dv: &Derivation) {
    let m = &dv.model;
    o.push_str("\n## 8. The model: equations of motion and boundary conditions\n\n");
    for e in dv.equations.iter().filter(|e| !e.eliminated) {
        let n = eq_name_latex(m, &e.coord);
        let kind = match e.kind {
            EqKind::Ode => "ODE",
            EqKind::Field => "field equation",
            EqKind::Boundary => "boundary condition",
        };
        let _ = writeln!(
            o,
            "### ${n}$ ({kind}; leading order ${}$, {})\n",
            order_str(e.leading),
            e.drop
                .map(|d| format!("terms ${}$ and smaller dropped", order_str(e.leading + d)))
                .unwrap_or("no pruning".into())
        );
        display(o, "0", &expr_latex(m, &e.total));
        term_table(o, m, &e.total, Some(&e.coord));
        let (acc, _) = split_accelerations(&e.total);
        if !acc.is_empty() {
            o.push_str("Terms linear in the accelerations (mass-matrix row): ");
            let parts: Vec<String> = acc
                .iter()
                .map(|(a, c)| format!("${}$: ${}$", atom_latex(m, a), expr_latex(m, c)))
                .collect();
            o.push_str(&parts.join("; "));
            o.push_str("\n\n");
        }
    }
}

fn boundary_conditions(o: &mut String, dv: &Derivation) {
    let m = &dv.model;
    let mut g = Vec::new();
    for f in m.fields() {
        for dx in 0..3u8 {
            let a = Atom::Field {
                sym: f,
                dt: 0,
                dx,
                at: Point::Lo,
            };
            if m.vanishes_at_root(&a) {
                g.push(format!("${} = 0$", atom_latex(m, &a)));
            }
        }
    }
    if !g.is_empty() {
        let _ = writeln!(
            o,
            "Geometric boundary conditions at $x = 0$: {}\n",
            g.join(", ")
        );
    }
}

fn audit(o: &mut String, dv: &Derivation) {
    let m = &dv.model;
    o.push_str("## 9. Audit: what the pruning dropped\n\n| where | term | order | leading | rule |\n|---|---|---|---|---|\n");
    let mut kin_count = 0usize;
    for d in &dv.audit.dropped {
        if d.stage == "kinematics" {
            kin_count += 1;
            continue;
        }
        let _ = writeln!(
            o,
            "| {} | ${}$ | ${}$ | {} | {} |",
            d.stage,
            expr_latex(m, &d.term),
            order_str(d.order),
            d.leading
                .map(|l| format!("${}$", order_str(l)))
                .unwrap_or_default(),
            d.rule
        );
    }
    let _ = writeln!(
        o,
        "\nKinematics: {kin_count} terms dropped by `neglect ... in kinematics` rules:\n"
    );
    for r in m
        .neglects
        .iter()
        .filter(|r| r.target == crate::mechanics::model::TargetIR::Kinematics)
    {
        let _ = writeln!(o, "- ${}$: {}", atom_latex(m, &r.pattern), r.reason);
    }
}

/// Split an equation into its terms linear in second time derivatives (coefficient per
/// acceleration) and the rest.
pub fn split_accelerations(e: &Expr) -> (Vec<(Atom, Expr)>, Expr) {
    let mut acc: Vec<(Atom, Expr)> = Vec::new();
    let mut rest = Expr::zero();
    for (m, c) in &e.terms {
        let a = m.0.iter().find(|(a, _)| match a {
            Atom::Coord { dt, .. } | Atom::Field { dt, .. } => *dt == 2,
            _ => false,
        });
        match a {
            Some((a, 1)) => {
                let coef = Expr::term(
                    c.clone(),
                    Monomial(m.0.iter().filter(|(b, _)| b != a).cloned().collect()),
                );
                match acc.iter_mut().find(|(b, _)| b == a) {
                    Some((_, e)) => e.add_assign(&coef),
                    None => acc.push((a.clone(), coef)),
                }
            }
            _ => rest.add_term(m.clone(), c.clone()),
        }
    }
    (acc, rest)
}

fn at_line(source: &str, span: crate::syntax::ast::Span) -> String {
    let (l, c) = crate::syntax::diagnostic::line_col(source, span.start);
    format!("{l}:{c}")
}

/// One residual term for people: its order, the term, the equations it comes from and the
/// dropped term (with its spec rule) that would have balanced it.
pub(crate) fn residual_line(
    dv: &Derivation,
    pa: &crate::reduction::audit::PowerAudit,
    t: &crate::reduction::audit::ResidualTerm,
    file: &str,
    source: &str,
) -> String {
    use crate::print::spec::{atom_text, expr_text};
    let m = &dv.model;
    let from: Vec<String> = t
        .sources
        .iter()
        .map(|(a, _)| format!("equation {}", atom_text(m, a)))
        .collect();
    let partner = match &t.partner {
        Some(p) => format!(
            "{} partner `{}` dropped in {} by {}{}",
            if p.exact { "its" } else { "likely" },
            expr_text(m, &p.term),
            p.stage,
            p.rule,
            p.span
                .map(|s| format!(" ({file}:{})", at_line(source, s)))
                .unwrap_or_default()
        ),
        None if pa.kinematic_rules.is_empty() => {
            "no dropped term of the same factors and order balances it".to_string()
        }
        None => format!(
            "no dropped term of the same factors and order balances it; rules before the equations: {}",
            pa.kinematic_rules
                .iter()
                .map(|(r, s)| format!("`{r}` ({file}:{})", at_line(source, *s)))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    format!(
        "order {}: `{}` in {}; {}",
        t.order,
        expr_text(m, &t.term),
        from.join(" + "),
        partner
    )
}

/// `model-gen check`'s warning: the residual terms above the accepted order, if any.
pub fn residual_warning(
    dv: &Derivation,
    pa: &crate::reduction::audit::PowerAudit,
    file: &str,
    source: &str,
) -> Option<String> {
    let over = pa.unaccepted();
    let mut o = String::new();
    if pa.incomplete {
        let _ = writeln!(
            o,
            "warning: power balance: the audit's step budget ran out; the residual below may hold exact derivatives"
        );
    }
    if over.is_empty() {
        return (!o.is_empty()).then_some(o);
    }
    let lead = over.iter().map(|t| t.order).min().unwrap_or_default();
    let accepted = match &pa.accepted {
        Some(a) => format!(
            "the spec accepts order {} and higher ({file}:{})",
            a.order,
            at_line(source, a.span)
        ),
        None => "the spec accepts none (`residual order N \"reason\"` states one)".into(),
    };
    let _ = writeln!(
        o,
        "warning: power balance: {} unpaired term{} of leading order {lead}; {accepted}",
        over.len(),
        if over.len() == 1 { "" } else { "s" }
    );
    for t in over {
        let _ = writeln!(o, "  {}", residual_line(dv, pa, t, file, source));
    }
    Some(o)
}

/// The report's power-balance section.
pub fn power_audit_section(
    dv: &Derivation,
    pa: &crate::reduction::audit::PowerAudit,
    file: &str,
    source: &str,
) -> String {
    let mut o = String::new();
    o.push_str(
        "## 10. Power balance of the reduced model\n\n\
         The power of the equations the modes see, Σ_r u_r (F_r + F*_r), without the input \
         power and the `dissipative` effects, reduced modulo exact time derivatives and \
         integration by parts in x. A consistent model leaves nothing: every term below does \
         work that no kinetic or potential energy accounts for.\n\n",
    );
    match &pa.accepted {
        Some(a) => {
            let _ = writeln!(
                o,
                "The spec accepts a residual of order {} and higher ({file}:{}): {}\n",
                a.order,
                at_line(source, a.span),
                a.reason
            );
        }
        None => o.push_str("The spec declares no accepted residual order.\n\n"),
    }
    if pa.incomplete {
        o.push_str(
            "The audit's step budget ran out: some terms below may be exact derivatives.\n\n",
        );
    }
    if pa.residual.is_empty() {
        o.push_str("Residual: none.\n");
        return o;
    }
    let _ = writeln!(
        o,
        "Residual: {} terms, leading order {}; {} above the accepted order.\n",
        pa.residual.len(),
        pa.leading().unwrap_or_default(),
        pa.unaccepted().len()
    );
    for t in &pa.residual {
        let _ = writeln!(o, "- {}", residual_line(dv, pa, t, file, source));
    }
    o
}
