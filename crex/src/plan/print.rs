//! Plans as text (one instruction a line, loop bodies indented) and JSON.

use super::{Instr, Mask, Op, Plan, Repeat, ScopeKind};
use serde::Serialize;
use std::fmt;

impl fmt::Display for Op {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Op::Base => f.write_str("base"),
            Op::Exec { components, mask } => {
                write!(f, "exec {components}")?;
                match mask {
                    Mask::All => Ok(()),
                    Mask::Above(t) => write!(f, " if I > {t}"),
                }
            }
            Op::Open(ScopeKind::Overlay) => f.write_str("open overlay"),
            Op::Open(ScopeKind::Buffer) => f.write_str("open buffer"),
            Op::Close => f.write_str("close"),
            Op::Repeat {
                repeat: Repeat::Times(k),
                end,
            } => write!(f, "repeat {k} (to {end})"),
            Op::Repeat {
                repeat: Repeat::UntilEmpty { components },
                end,
            } => write!(f, "repeat until no {components} ray (to {end})"),
            Op::EndRepeat { start } => write!(f, "end repeat (from {start})"),
            Op::ImportanceMap => f.write_str("importance-map"),
            Op::DropPending => f.write_str("drop-pending"),
        }
    }
}

impl Plan {
    /// The text listing: `pc  instruction` with loop bodies and scopes
    /// indented, and the source span of each instruction.
    pub fn listing(&self) -> String {
        let mut out = String::new();
        let mut indent = 0usize;
        for (pc, Instr { op, span }) in self.instrs.iter().enumerate() {
            if matches!(op, Op::Close | Op::EndRepeat { .. }) {
                indent = indent.saturating_sub(1);
            }
            let text = format!("{:indent$}{op}", "", indent = indent * 2);
            let at = if span.is_empty() {
                String::new()
            } else {
                format!("  @{span}")
            };
            out.push_str(&format!("{pc:>4}  {text:<40}{at}\n"));
            if matches!(op, Op::Open(_) | Op::Repeat { .. }) {
                indent += 1;
            }
        }
        out
    }
}

impl fmt::Display for Plan {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.listing())
    }
}

#[derive(Serialize)]
#[serde(tag = "op", rename_all = "kebab-case")]
enum JsonOp {
    Base,
    Exec {
        components: super::ComponentSet,
        #[serde(skip_serializing_if = "Option::is_none")]
        above: Option<super::Ratio>,
    },
    Open {
        scope: ScopeKind,
    },
    Close,
    Repeat {
        #[serde(skip_serializing_if = "Option::is_none")]
        times: Option<u32>,
        #[serde(skip_serializing_if = "Option::is_none")]
        until_empty: Option<super::ComponentSet>,
        end: usize,
    },
    EndRepeat {
        start: usize,
    },
    ImportanceMap,
    DropPending,
}

#[derive(Serialize)]
struct JsonInstr {
    #[serde(flatten)]
    op: JsonOp,
    span: [usize; 2],
}

impl Serialize for Plan {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let instrs: Vec<JsonInstr> = self
            .instrs
            .iter()
            .map(|i| JsonInstr {
                op: match i.op {
                    Op::Base => JsonOp::Base,
                    Op::Exec { components, mask } => JsonOp::Exec {
                        components,
                        above: match mask {
                            Mask::All => None,
                            Mask::Above(t) => Some(t),
                        },
                    },
                    Op::Open(scope) => JsonOp::Open { scope },
                    Op::Close => JsonOp::Close,
                    Op::Repeat { repeat, end } => match repeat {
                        Repeat::Times(k) => JsonOp::Repeat {
                            times: Some(k),
                            until_empty: None,
                            end,
                        },
                        Repeat::UntilEmpty { components } => JsonOp::Repeat {
                            times: None,
                            until_empty: Some(components),
                            end,
                        },
                    },
                    Op::EndRepeat { start } => JsonOp::EndRepeat { start },
                    Op::ImportanceMap => JsonOp::ImportanceMap,
                    Op::DropPending => JsonOp::DropPending,
                },
                span: [i.span.start, i.span.end],
            })
            .collect();
        instrs.serialize(s)
    }
}
