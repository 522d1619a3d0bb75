"""``hanoi-tamp instance ...`` and ``hanoi-tamp scene``: sample, inspect and render instances."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from hanoi_tamp.cli.errors import user_errors
from hanoi_tamp.errors import BadInputError
from hanoi_tamp.robots import BUILTIN_ROBOTS, DEFAULT_ROBOT, load_robot
from hanoi_tamp.world.instance import HanoiInstance, sample_instance

instance_app = typer.Typer(
    help="Sample and inspect Humanoid Hanoi instances.", no_args_is_help=True
)

RobotOption = Annotated[
    str, typer.Option(help=f"built-in robot ({', '.join(BUILTIN_ROBOTS)}) or a spec file")
]


def make_instance(seed: int, boxes: int, dr: bool, robot: str) -> HanoiInstance:
    """Sample an instance; with DR the scales are drawn for the robot's bodies and joints."""
    from hanoi_tamp.world.scene import robot_body_and_joint_names

    spec = load_robot(robot)
    bodies, joints = robot_body_and_joint_names(spec) if dr else ((), ())
    return sample_instance(
        seed, n_boxes=boxes, robot=robot, dr=dr, body_names=bodies, joint_names=joints
    )


def resolve_instance(seed: int | None, instance: Path | None, boxes: int, dr: bool, robot: str):
    if (seed is None) == (instance is None):
        raise BadInputError("give exactly one of --seed S or --instance FILE")
    if instance is not None:
        return HanoiInstance.load(instance)
    return make_instance(seed, boxes, dr, robot)


def describe(instance: HanoiInstance) -> str:
    lines = [
        f"instance seed {instance.seed}, robot {instance.robot}, radius {instance.radius:.2f} m, "
        f"dynamics randomization {'on' if instance.dr_enabled else 'off'}",
    ]
    for tower in instance.towers:
        role = {instance.start_tower: " (start)", instance.goal_tower: " (goal)"}.get(
            tower.name, ""
        )
        lines.append(f"  {tower.name}: ({tower.x:+.2f}, {tower.y:+.2f}) yaw {tower.yaw:+.2f}{role}")
    for box in instance.boxes:
        size = " x ".join(f"{s:.3f}" for s in box.size)
        mass = f"{box.mass:.2f} kg"
        lines.append(
            f"  {box.name}: {size} m, {mass}, friction {box.friction:.2f} ({box.category})"
        )
    if instance.dynamics is not None:
        lines.append(f"  communication delay {instance.dynamics.comm_delay * 1000:.1f} ms")
    return "\n".join(lines)


@instance_app.command("sample")
def sample_command(
    seed: Annotated[int, typer.Option(help="random seed; the same seed gives the same instance")],
    out: Annotated[Path, typer.Option(help="JSON file to write")],
    boxes: Annotated[int, typer.Option(help="number of boxes")] = 3,
    dr: Annotated[bool, typer.Option(help="draw dynamics randomization too")] = False,
    robot: RobotOption = DEFAULT_ROBOT,
) -> None:
    """Sample an instance from the published distribution and save it.

    Example: hanoi-tamp instance sample --seed 7 --dr --out runs/seed7.json
    """
    with user_errors():
        instance = make_instance(seed, boxes, dr, robot)
        out.parent.mkdir(parents=True, exist_ok=True)
        instance.save(out)
        typer.echo(describe(instance))
        typer.echo(f"wrote {out}")


@instance_app.command("show")
def show_command(path: Annotated[Path, typer.Argument(help="instance JSON file")]) -> None:
    """Print an instance file's towers, boxes and randomization."""
    with user_errors():
        typer.echo(describe(HanoiInstance.load(path)))


def scene_command(
    png: Annotated[Path, typer.Option(help="PNG file to write")],
    seed: Annotated[int | None, typer.Option(help="sample the instance from this seed")] = None,
    instance: Annotated[Path | None, typer.Option(help="instance JSON file")] = None,
    boxes: Annotated[int, typer.Option(help="number of boxes (with --seed)")] = 3,
    dr: Annotated[bool, typer.Option(help="dynamics randomization (with --seed)")] = False,
    robot: RobotOption = DEFAULT_ROBOT,
    camera: Annotated[str, typer.Option(help="overview, follow or head")] = "overview",
    settle: Annotated[float, typer.Option(help="simulated seconds before the picture")] = 0.0,
) -> None:
    """Render an instance's scene headless to a PNG.

    Example: hanoi-tamp scene --robot h1 --seed 3 --png scene.png
    """
    with user_errors():
        from hanoi_tamp.backends.mujoco_backend import MujocoBackend
        from hanoi_tamp.world.render import SceneRenderer
        from wbc.signals import JointTargets

        chosen = resolve_instance(seed, instance, boxes, dr, robot)
        if instance is None:
            chosen = chosen.model_copy(update={"robot": robot})
        backend = MujocoBackend(chosen, robot if instance is None else None)
        backend.reset()
        hold = JointTargets.hold(backend.robot.standing_q)
        for _ in range(int(round(settle / backend.control_dt))):
            backend.step(hold)
        with SceneRenderer(backend.model, camera) as renderer:
            renderer.save_png(backend.data, png)
        typer.echo(f"wrote {png} ({camera} camera, t = {backend.time:.2f} s)")


def register(app: typer.Typer) -> None:
    app.add_typer(instance_app, name="instance")
    app.command("scene")(scene_command)
