"""The library's defaults are the CLI's: every `offboard fly` flag left out gives the FlyOptions
field's default, so the flights the tests make through FlyOptions are the flights users get."""

import argparse
import dataclasses

from offboard.app.authority import Start
from offboard.app.flight import SHADOW_FLOWN, FlyOptions
from offboard.commands.fly import add_arguments, options_from_args

#: parser dest -> FlyOptions field, where the names differ; "no_X" flags negate the field X
DEST_TO_FIELD = {"connect": "url", "timeout": "connect_timeout", "inject_nan": "inject_nan_at"}
#: flags that are not flight options (how the result is shown, the process's priority)
NOT_FLIGHT_OPTIONS = {"help", "no_dashboard", "json", "rt_priority"}
#: fields no flag sets (the command derives them: the dashboard decides the echo)
NOT_FLAGS = {"echo_events", "title"}
#: flags whose None means "the FlyOptions default, or SHADOW_FLOWN's with --shadow"
RESOLVED = set(SHADOW_FLOWN)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser()
    add_arguments(p)
    return p


def _field_of(dest: str) -> tuple[str, bool]:
    """(FlyOptions field, negated) for a parser dest."""
    if dest.startswith("no_"):
        return dest[3:], True
    return DEST_TO_FIELD.get(dest, dest), False


def test_every_fly_flag_defaults_to_the_flyoptions_field():
    fields = {f.name: f for f in dataclasses.fields(FlyOptions)}
    seen = set()
    for action in _parser()._actions:
        if action.dest in NOT_FLIGHT_OPTIONS:
            continue
        name, negated = _field_of(action.dest)
        assert name in fields, f"--{action.dest}: no FlyOptions field {name!r} (map it here)"
        seen.add(name)
        if action.required:  # --connect, --mission: no default on the command line
            continue
        want = fields[name].default
        got = action.default
        if negated:
            got = not got
        if isinstance(want, Start):
            want = want.value
        if name in RESOLVED:
            assert got is None, (name, got)  # resolved below to the field's default
            continue
        assert got == want, f"--{action.dest}: parser default {got!r}, FlyOptions {want!r}"
    assert seen | NOT_FLAGS == set(fields), set(fields) - seen - NOT_FLAGS


def test_a_bare_command_line_gives_the_default_flyoptions():
    args = _parser().parse_args(["--connect", "udpin://0.0.0.0:14540", "--mission", "m"])
    assert options_from_args(args) == FlyOptions(url="udpin://0.0.0.0:14540", mission="m")
    assert FlyOptions(url="u").output == "rates"  # what current PX4 flies (v1.14+)


def test_shadow_flies_px4_native_on_position_setpoints():
    args = _parser().parse_args(["--connect", "u", "--mission", "m", "--shadow"])
    opts = options_from_args(args)
    assert (opts.controller, opts.output) == ("px4-native", "position")
    assert opts.shadow == "ehgo-rls-di"
