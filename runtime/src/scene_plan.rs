//! A plan bound to its scene: the only plan the renderer accepts.
//!
//! [`ScenePlan::bind`] lowers a checked crex and prunes it for one scene's
//! component-transition graph (steps for components no material of the scene produces are
//! removed, and the verifier has shown each pass keeps the executed-path language under that
//! graph). The pruned plan is right for that scene only: on a scene with glass, a plan
//! pruned for an all-diffuse box has lost its `T` and `R` steps. So the bound plan carries
//! the scene's fingerprint and graph, and [`crate::render()`] refuses it for any other
//! scene, as naga's back ends accept only a validated module.

use crex::Checked;
use crex::machine::Graph;
use crex::plan::{Band, BraceGroup, Pass, PassReport, Plan};

use crate::backend::transition_graph;
use crate::scene::Scene;

/// The crex that computes every path: `(DGSTRM)*`, a full path tracer.
pub const FULL_CREX: &str = "(DGSTRM)*";

/// A checked crex lowered for one scene, pruned for its transition graph unless asked not
/// to be.
#[derive(Clone, Debug)]
pub struct ScenePlan {
    checked: Checked,
    plan: Plan,
    reports: Vec<PassReport>,
    scene_name: String,
    fingerprint: u64,
    graph: Graph,
}

/// Why a bound plan cannot render a scene.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SceneMismatch {
    /// The scene the plan was bound to.
    pub bound: String,
    /// The scene it was asked to render.
    pub scene: String,
}

impl std::fmt::Display for SceneMismatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.bound == self.scene {
            write!(
                f,
                "the plan was bound to another build of scene `{}` (its geometry or materials differ): bind the crex to the scene it renders",
                self.bound
            )
        } else {
            write!(
                f,
                "the plan was bound to scene `{}` and cannot render scene `{}`: its pruning holds for the scene it was bound to only",
                self.bound, self.scene
            )
        }
    }
}

impl std::error::Error for SceneMismatch {}

impl ScenePlan {
    /// Lowers `checked` and prunes it for `scene`: every optimisation pass, against the
    /// scene's transition graph.
    pub fn bind(scene: &Scene, checked: &Checked) -> ScenePlan {
        let graph = transition_graph(scene);
        let (plan, reports) = crex::plan::optimize(&crex::plan::lower(checked), &graph);
        ScenePlan::new(scene, checked, plan, reports, graph)
    }

    /// Lowers `checked` for `scene` without any optimisation pass: the plan as written (for
    /// measuring what pruning saves).
    pub fn bind_unpruned(scene: &Scene, checked: &Checked) -> ScenePlan {
        let graph = transition_graph(scene);
        ScenePlan::new(
            scene,
            checked,
            crex::plan::lower(checked),
            Vec::new(),
            graph,
        )
    }

    /// `(DGSTRM)*` bound to `scene`: the full path tracer.
    pub fn full(scene: &Scene) -> ScenePlan {
        let checked = crex::check_str(FULL_CREX).expect("the full crex is valid");
        ScenePlan::bind(scene, &checked)
    }

    fn new(
        scene: &Scene,
        checked: &Checked,
        plan: Plan,
        reports: Vec<PassReport>,
        graph: Graph,
    ) -> ScenePlan {
        ScenePlan {
            checked: checked.clone(),
            plan,
            reports,
            scene_name: scene.name.clone(),
            fingerprint: scene.fingerprint(),
            graph,
        }
    }

    /// The pre-selective guidance (the items before the first `{`) bound to the same scene
    /// in the same way (pruned or not); `None` when nothing comes before the first `{`.
    pub fn pre_selective(&self, scene: &Scene) -> Option<ScenePlan> {
        let prefix = self.checked.pre_selective()?;
        // `bind` runs every pass and reports each; `bind_unpruned` runs none.
        Some(if self.reports.is_empty() {
            ScenePlan::bind_unpruned(scene, &prefix)
        } else {
            ScenePlan::bind(scene, &prefix)
        })
    }

    /// The checked expression the plan was lowered from.
    pub fn checked(&self) -> &Checked {
        &self.checked
    }

    /// The plan the interpreter runs.
    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// What each optimisation pass removed (empty when bound unpruned).
    pub fn reports(&self) -> &[PassReport] {
        &self.reports
    }

    /// Plan steps the passes removed for this scene.
    pub fn removed_steps(&self) -> usize {
        self.reports.iter().map(|r| r.removed.len()).sum()
    }

    /// Plan steps the scene-specific pass removed (components no material produces).
    pub fn pruned_steps(&self) -> usize {
        self.reports
            .iter()
            .filter(|r| r.pass == Pass::RemoveUnproducible)
            .map(|r| r.removed.len())
            .sum()
    }

    /// The transition graph the plan was pruned for.
    pub fn graph(&self) -> &Graph {
        &self.graph
    }

    /// The name of the scene the plan is bound to.
    pub fn scene_name(&self) -> &str {
        &self.scene_name
    }

    /// The `{ }` groups of the crex, in source order.
    pub fn brace_groups(&self) -> &[BraceGroup] {
        self.plan.brace_groups()
    }

    /// The importance bands of the crex's `{ }` groups.
    pub fn bands(&self) -> Vec<Band> {
        self.plan.brace_bands()
    }

    /// Whether the plan has a `{ }` group, i.e. reads an importance map.
    pub fn is_selective(&self) -> bool {
        !self.plan.brace_groups().is_empty()
    }

    /// `Ok` when `scene` is the scene the plan was bound to.
    pub fn check_scene(&self, scene: &Scene) -> Result<(), SceneMismatch> {
        if scene.fingerprint() == self.fingerprint && transition_graph(scene) == self.graph {
            Ok(())
        } else {
            Err(SceneMismatch {
                bound: self.scene_name.clone(),
                scene: scene.name.clone(),
            })
        }
    }
}
