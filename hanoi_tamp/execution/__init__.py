"""Plan to motion: behaviour-tree execution of symbolic plans, grounding, monitoring, replanning."""

from hanoi_tamp.execution.episode import run_episode
from hanoi_tamp.execution.executor import ExecutionConfig, Executor
from hanoi_tamp.execution.goal import EpisodeGoal
from hanoi_tamp.execution.grounding import SkillCall, SkillSpec, ground, physics_skills
from hanoi_tamp.execution.symbolic_world import Fault, SymbolicWorld, symbolic_skills
from hanoi_tamp.execution.tree import build_tree, tree_dot, tree_text
from hanoi_tamp.execution.world import BoxView, World, WorldView

__all__ = [
    "BoxView",
    "EpisodeGoal",
    "ExecutionConfig",
    "Executor",
    "Fault",
    "SkillCall",
    "SkillSpec",
    "SymbolicWorld",
    "World",
    "WorldView",
    "build_tree",
    "ground",
    "physics_skills",
    "run_episode",
    "symbolic_skills",
    "tree_dot",
    "tree_text",
]
