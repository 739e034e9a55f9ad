"""Scenes (proto/scenario.proto) in protobuf text format, as the C++ processes read them.

Interface:
    load_scene(path, fragments=()) -> scenario_pb2.Scenario
        Parses the file, then merges each `--set` fragment over it in order (text_format.Merge,
        the same merge semantics as the C++ loader: scalars are replaced, sub-messages merged).
    parse_scene(text, source_name, fragments=()) -> scenario_pb2.Scenario
    merge_fragments(scenario, fragments) -> scenario   (merged in place)
    SceneError      a syntax error or unknown field, "SOURCE:LINE:COLUMN: message"

A participant normally gets its scene inside Setup (already merged and validated by the
coupler); loading is only needed for `--check SCENE`.
"""
from google.protobuf import text_format

from .protocol import scenario_pb2


class SceneError(Exception):
    pass


def _merge(text, source_name, scenario):
    try:
        text_format.Merge(text, scenario)
    except text_format.ParseError as e:
        # ParseError's message starts with "LINE:COLUMN : " when the position is known.
        raise SceneError(f"{source_name}:{e}") from None


def merge_fragments(scenario, fragments):
    """Merges `--set` fragments over a scenario in order (numbered from 1 in messages)."""
    for number, fragment in enumerate(fragments, start=1):
        _merge(fragment, f"--set fragment {number} ('{fragment}')", scenario)
    return scenario


def parse_scene(text, source_name, fragments=()):
    scenario = scenario_pb2.Scenario()
    _merge(text, source_name, scenario)
    return merge_fragments(scenario, fragments)


def load_scene(path, fragments=()):
    try:
        with open(path) as f:
            text = f.read()
    except OSError as e:
        raise SceneError(f"cannot read scene {path}: {e.strerror}") from None
    return parse_scene(text, path, fragments)
