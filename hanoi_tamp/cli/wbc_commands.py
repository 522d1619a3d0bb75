"""``hanoi-tamp wbc ...``: run scripted directive programs through the whole-body controller."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Annotated

import typer

from hanoi_tamp.cli.errors import user_errors
from hanoi_tamp.cli.world_commands import RobotOption
from hanoi_tamp.errors import BadInputError
from hanoi_tamp.robots import DEFAULT_ROBOT

wbc_app = typer.Typer(
    help="Drive the whole-body controller with scripted directive programs.",
    no_args_is_help=True,
)

DISTANCE_SAMPLE = 0.5  # s between base positions summed into the distance walked
AFTER_FALL = 1.0  # s simulated after a fall, so a video shows it, then the run stops


def pedestal_hook(program, robot_start: tuple[float, float, float]):
    """The scene hook of a program's pedestal prop, placed ahead of the robot's start pose."""
    if program.pedestal is None:
        return None
    from hanoi_tamp.world.props import pedestal_with_box_hook

    x, y, yaw = robot_start
    p = program.pedestal
    return pedestal_with_box_hook(
        x + p.forward * math.cos(yaw),
        y + p.forward * math.sin(yaw),
        p.top_height,
        box_size=p.box_size,
        box_mass=p.box_mass,
        friction=p.friction,
        yaw=yaw,
    )


@wbc_app.command("demo")
def demo_command(
    program: Annotated[str, typer.Option(help="built-in program name or a YAML/JSON file")],
    robot: RobotOption = DEFAULT_ROBOT,
    seed: Annotated[int, typer.Option(help="instance seed (dynamics with --dr)")] = 0,
    dr: Annotated[bool, typer.Option(help="dynamics randomization")] = False,
    video: Annotated[Path | None, typer.Option(help="MP4 file to write (30 fps)")] = None,
    camera: Annotated[str, typer.Option(help="video camera: follow, overview or head")] = "follow",
    controller: Annotated[
        str, typer.Option(help="controller: model-based (hold: a stand-in for tests)")
    ] = "model-based",
) -> None:
    """Run a directive program on the simulated robot; print falls, distance, speed.

    The towers of the seed's instance are moved 40 m away so the floor is open.
    Exit codes: 0 done, 1 the robot fell, 2 bad input.

    Example: hanoi-tamp wbc demo --program walk-square --video square.mp4
    """
    with user_errors():
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

        from hanoi_tamp.backends.mujoco_backend import MujocoBackend
        from hanoi_tamp.robots import load_robot
        from hanoi_tamp.world.props import far_towers_instance
        from wbc.errors import DirectiveError
        from wbc.factory import make_controller
        from wbc.program import load_program

        spec = load_robot(robot)
        chosen = load_program(program, spec.nominal_base_height)
        instance = far_towers_instance(seed, dr, spec)
        backend = MujocoBackend(
            instance, spec, spec_hook=pedestal_hook(chosen, instance.robot_start)
        )
        wbc = make_controller(spec, backend.control_dt, controller)
        chosen.validate(wbc.limits)
        recorder = None
        if video is not None:
            from hanoi_tamp.world.render import VideoRecorder

            recorder = VideoRecorder(backend.model, video, fps=30, camera=camera)

        proprio = backend.reset()
        wbc.reset(proprio)
        base = backend.index.base_body
        start_xy = backend.data.xpos[base][:2].copy()
        last_xy, next_sample, distance = start_xy.copy(), DISTANCE_SAMPLE, 0.0
        busy, fallbacks, ticks = 0.0, 0, 0
        stop_at, fell_at = chosen.duration, None
        console = Console(stderr=True)
        try:
            with Progress(
                TextColumn("[progress.description]{task.description}"),
                BarColumn(),
                TextColumn("{task.completed:.1f}/{task.total:.1f} s simulated"),
                TimeRemainingColumn(),
                console=console,
                transient=True,
            ) as progress:
                task = progress.add_task(chosen.name, total=chosen.duration)
                if recorder is not None:
                    recorder.maybe_capture(backend.data)
                while backend.time < stop_at - 1e-9:
                    now = backend.time
                    began = time.perf_counter()
                    try:
                        targets = wbc.step(proprio, chosen.directive_at(now))
                    except DirectiveError as error:
                        raise BadInputError(
                            f"program {chosen.name!r} at t = {now:.2f} s: {error}"
                        ) from None
                    proprio = backend.step(targets)
                    busy += time.perf_counter() - began
                    ticks += 1
                    fallbacks += bool(wbc.diagnostics.fallback)
                    if recorder is not None:
                        recorder.maybe_capture(backend.data)
                    if backend.time >= next_sample - 1e-9:
                        xy = backend.data.xpos[base][:2].copy()
                        distance += float(math.dist(xy, last_xy))
                        last_xy, next_sample = xy, next_sample + DISTANCE_SAMPLE
                    if fell_at is None and any(e.kind == "fall" for e in backend.events):
                        fell_at = backend.time
                        stop_at = min(chosen.duration, fell_at + AFTER_FALL)
                    if ticks % 10 == 0:
                        idx = chosen.segment_index(now)
                        label = chosen.segments[idx].label or f"segment {idx}"
                        progress.update(
                            task, completed=backend.time, description=f"{chosen.name}: {label}"
                        )
        finally:
            if recorder is not None:
                recorder.close()

        end_xy = backend.data.xpos[base][:2]
        distance += float(math.dist(end_xy, last_xy))
        simulated = backend.time
        typer.echo(
            f"program {chosen.name}: {simulated:.2f} of {chosen.duration:.2f} s simulated, "
            f"robot {spec.name}, seed {seed}, DR {'on' if dr else 'off'}, controller {controller}"
        )
        typer.echo(
            f"real-time factor {simulated / max(busy, 1e-9):.1f}x (controller + physics, "
            f"{1000 * busy / max(ticks, 1):.2f} ms per {1000 * backend.control_dt:.0f} ms tick)"
        )
        typer.echo(
            f"distance walked {distance:.2f} m (base path, sampled every {DISTANCE_SAMPLE} s), "
            f"net displacement {math.dist(end_xy, start_xy):.2f} m"
        )
        if fallbacks:
            typer.echo(f"controller fallback on {fallbacks} of {ticks} ticks")
        events = backend.events
        if events:
            for event in events:
                typer.echo(f"event: {event.kind} at {event.time:.2f} s: {event.detail}")
        else:
            typer.echo("events: none")
        if recorder is not None:
            typer.echo(f"wrote {video} ({recorder.frames} frames, {camera} camera)")
        falls = [e for e in events if e.kind == "fall"]
        if falls:
            typer.echo(f"error: the robot fell at {falls[0].time:.2f} s", err=True)
            raise typer.Exit(1)


@wbc_app.command("programs")
def programs_command() -> None:
    """List the built-in directive programs."""
    with user_errors():
        from wbc.program import BUILTIN_PROGRAMS, builtin_program

        for name in BUILTIN_PROGRAMS:
            typer.echo(builtin_program(name).describe())


def register(app: typer.Typer) -> None:
    app.add_typer(wbc_app, name="wbc")
