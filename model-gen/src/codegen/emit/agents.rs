//! `agent_forces`: one energy channel's share of the forces, only the terms of that agent
//! (an effect bit's groups, or the terms that read an input). The runtime's default takes
//! f − f(without the agent) with a second full `forces` call; this is the same sum
//! without the cancellation, at the cost of the agent's terms alone.

use super::{group_by_mask, Emitter, Group};
use crate::codegen::discretize::TimeFactor;
use crate::syntax::diagnostic::Diagnostic;
use std::fmt::Write;

impl Emitter<'_> {
    /// The force groups of an agent, each restricted to the agent's terms (`keep`), in the
    /// order `forces` evaluates them; groups left empty are dropped.
    fn agent_groups(&self, keep: impl Fn(u64, usize) -> bool) -> Result<Vec<Group>, Diagnostic> {
        let mut groups = Vec::new();
        for (mask, ks) in group_by_mask(self.lay, false) {
            let ks: Vec<usize> = ks.into_iter().filter(|k| keep(mask, *k)).collect();
            if ks.is_empty() {
                continue;
            }
            groups.push(Group {
                comment: self.group_label(mask),
                open: self.group_open(mask),
                counter: self.counter("agent_forces", mask),
                terms: ks.iter().map(|k| self.term(*k)).collect::<Result<_, _>>()?,
            });
        }
        Ok(groups)
    }

    /// One match arm's body from an agent's groups, and the split parts it calls (named
    /// after the agent, so that the parts of different agents do not collide).
    fn agent_body(&self, groups: &[Group], tag: &str) -> (String, String) {
        let prefix = format!("{}_agent_{tag}", self.name);
        self.split_body_as(groups, &self.forces_part(), &prefix)
    }

    /// The `agent_forces` override of the `Model` impl, and the items its split bodies
    /// need. An agent with no terms falls to the arm that leaves `f` zero.
    pub(super) fn agent_forces_fn(&self) -> Result<(String, String), Diagnostic> {
        let (rt, lay) = (self.rt, self.lay);
        let mut arms = String::new();
        let mut items = String::new();
        for b in 0..lay.effects.len() {
            let groups = self.agent_groups(|mask, _| mask & (1u64 << b) != 0)?;
            if groups.is_empty() {
                continue;
            }
            let (body, parts) = self.agent_body(&groups, &format!("e{b}"));
            let _ = writeln!(arms, "{rt}::model::Agent::Effect({b}) => {{\n{body}}}");
            items.push_str(&parts);
        }
        for (k, input) in lay.inputs.iter().enumerate() {
            let reads = |t: usize| {
                lay.terms[t]
                    .time
                    .iter()
                    .any(|f| matches!(f, TimeFactor::Input { sym, .. } if sym == input))
            };
            let groups = self.agent_groups(|_, t| reads(t))?;
            if groups.is_empty() {
                continue;
            }
            let (body, parts) = self.agent_body(&groups, &format!("i{k}"));
            let _ = writeln!(arms, "{rt}::model::Agent::Input({k}) => {{\n{body}}}");
            items.push_str(&parts);
        }
        let code = format!(
            r#"
    fn agent_forces(&self, at: &{rt}::model::Point, agent: {rt}::model::Agent, full: &[f64], f: &mut [f64]) -> Result<(), {rt}::model::ModelError> {{
{prelude}
        match agent {{
{arms}            _ => {{}}
        }}
        Ok(())
    }}
"#,
            prelude = self.forces_prelude(),
        );
        Ok((code, items))
    }
}
