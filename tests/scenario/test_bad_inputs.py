# ruff: noqa: E501 - the table holds whole error messages, one a line
"""A table of bad inputs, each with the exact error it must give.

Every YAML case edits the small valid scenario ``BASE`` of ``scenario_cases.py`` (its line numbers are
in the expected messages), is loaded as ``s.yaml`` and has its world built and its team located,
which runs every check. Every CSV case is a team file ``team.csv`` applied to ``BASE`` with
:meth:`Scenario.with_team`. Messages that quote computed geometry are regular expressions.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from scenario_cases import BASE, load_checked

from terracover.errors import ScenarioError
from terracover.io.team import read_team_csv
from terracover.scenario import LIMITS, SECTIONS, RobotSpec, Scenario


def edit(old: str, new: str, text: str = BASE) -> str:
    """``text`` with its one occurrence of ``old`` replaced by ``new``."""
    assert text.count(old) == 1, old
    return text.replace(old, new)


def region(expr: str) -> str:
    """``BASE`` with the ground's one region replaced by the YAML list ``[expr]``."""
    return edit('["x >= 0"]', "[" + expr + "]")


YAML_CASES = [
    # syntax
    (
        "yaml-unclosed-flow",
        edit("[0.4, 0.6]}", "[0.4, 0.6}"),
        "s.yaml:17:42: malformed YAML: expected ',' or ']', but got '}' (while parsing a flow sequence that starts at line 17, column 33)",
    ),
    (
        "yaml-tab",
        edit("  speed_limit: 0.2", "\tspeed_limit: 0.2"),
        "s.yaml:21:1: malformed YAML: found character '\\t' that cannot start any token (YAML does not allow tabs for indentation; use spaces)",
    ),
    (
        "yaml-two-documents",
        BASE + "---\nname: other\n",
        "s.yaml: expected exactly one YAML document",
    ),
    ("yaml-empty", "", "s.yaml: the file is empty"),
    ("yaml-only-comment", "# nothing here\n", "s.yaml: the file is empty"),
    (
        "yaml-alias",
        edit("  mean: [0.0, 0.0]", "  mean: &m [0.0, 0.0]").replace(
            "position: [0.4, 0.6]", "position: *m"
        ),
        "s.yaml:17:33: expected plain data, found a YAML alias (*name); write the value out",
    ),
    (
        "yaml-python-tag",
        edit("name: base", "name: !!python/object/apply:os.system ['ls']"),
        "s.yaml:1:7: expected plain data, found the YAML tag '!!python/object/apply:os.system'",
    ),
    (
        "yaml-duplicate-key",
        edit("  steps: 100", "  steps: 100\n  dt: 0.1"),
        "s.yaml:25:3: simulation.dt: expected each key once, found 'dt' again (first on line 23)",
    ),
    (
        "yaml-int-key",
        edit("name: base", "name: base\n1: one"),
        "s.yaml:2:1: expected a string as key, found 1 (put it in quotes)",
    ),
    (
        "yaml-top-list",
        "- name\n- base\n",
        "s.yaml:1:1: expected a mapping (key: value), found a list of 2",
    ),
    (
        "yaml-bad-indent",
        edit("  dt: 0.033", "  dt: 0.033\n    steps: 5"),
        "s.yaml:24:10: malformed YAML: mapping values are not allowed here",
    ),
    (
        "yaml-merge-key",
        edit("controller: {gain: 1.0}", "controller: {<<: {gain: 1.0}}"),
        "s.yaml:19:14: expected plain data, found a YAML merge key (<<)",
    ),
    # wrong types
    (
        "type-name",
        edit("name: base", "name: 5"),
        "s.yaml:1:7: name: expected a string, found a number (5)",
    ),
    (
        "type-team",
        edit(
            "team:\n  - {species: rabbit, position: [0.4, 0.6]}\n  - {species: turtle, position: [-0.5, 0.2]}",
            "team: rabbit",
        ),
        "s.yaml:16:7: team: expected a list, found a string ('rabbit')",
    ),
    (
        "type-position-string",
        edit("[0.4, 0.6]", '"here"'),
        "s.yaml:17:33: team[0].position: expected a point [x, y] of two numbers, found a string ('here')",
    ),
    (
        "type-position-short",
        edit("[0.4, 0.6]", "[0.4]"),
        "s.yaml:17:33: team[0].position: expected a point [x, y] of two numbers, found a list of 1",
    ),
    (
        "type-covariance-row",
        edit("[[0.3, 0.0], [0.0, 0.3]]", "[[0.3, 0.0], 0.3]"),
        "s.yaml:15:28: density.covariance[1]: expected a row [a, b] of a 2 x 2 matrix [[a, b], [c, d]], found a number (0.3)",
    ),
    (
        "type-walls",
        edit("  speed_limit: 0.2", "  speed_limit: 0.2\n  walls: 1"),
        "s.yaml:22:10: filter.walls: expected true or false, found a number (1)",
    ),
    (
        "type-steps-float",
        edit("steps: 100", "steps: 1.5"),
        "s.yaml:24:10: simulation.steps: expected an integer from 0 to 1000000, found 1.5",
    ),
    (
        "type-dt-quoted",
        edit("dt: 0.033", 'dt: "0.033"'),
        "s.yaml:23:7: simulation.dt: expected a number, found a string ('0.033'); write it without quotes",
    ),
    (
        "type-arena-list",
        edit("arena: {xmin: -1.6, xmax: 1.6, ymin: -1.0, ymax: 1.0}", "arena: [-1.6, 1.6]"),
        "s.yaml:2:8: arena: expected a mapping (key: value), found a list of 2",
    ),
    (
        "type-inequality-number",
        region("0"),
        "s.yaml:6:10: terrains[0].regions[0][0]: expected an inequality such as 'x >= 0' (a string), found a number (0)",
    ),
    (
        "type-null-section",
        edit("controller: {gain: 1.0}", "controller:"),
        "s.yaml:19:12: controller: expected a mapping (key: value), found nothing (null)",
    ),
    # unknown keys
    (
        "unknown-top",
        edit("simulation:", "simulaton:"),
        "s.yaml:22:1: simulaton: unknown key 'simulaton' (allowed: name, description, arena, geometry, terrains, species, density, team, raster, geo, dynamics, controller, filter, simulation, schedule, mission, events); did you mean 'simulation'?",
    ),
    (
        "unknown-filter",
        edit("speed_limit: 0.2", "speed_limt: 0.2"),
        # The filter's keys are its declared settings: the list follows FilterConfig's fields.
        "s.yaml:21:3: filter.speed_limt: unknown key 'speed_limt' (allowed: "
        f"{', '.join(SECTIONS['filter'].allowed)}); did you mean 'speed_limit'?",
    ),
    (
        "unknown-robot",
        edit("{species: rabbit, position: [0.4, 0.6]}", "{species: rabbit, positon: [0.4, 0.6]}"),
        "s.yaml:17:23: team[0].positon: unknown key 'positon' (allowed: species, position, gain, heading); did you mean 'position'?",
    ),
    (
        "unknown-gaussian-key",
        edit("  mean: [0.0, 0.0]", "  mean: [0.0, 0.0]\n  weight: 2.0"),
        "s.yaml:15:3: density.weight: unknown key 'weight' (allowed: kind, mean, covariance)",
    ),
    (
        "unknown-no-hint",
        edit("controller: {gain: 1.0}", "controller: {gain: 1.0, zzz: 1}"),
        "s.yaml:19:25: controller.zzz: unknown key 'zzz' (allowed: gain, communication_radius)",
    ),
    (
        "communication-radius-negative",
        edit("controller: {gain: 1.0}", "controller: {gain: 1.0, communication_radius: -0.5}"),
        "s.yaml:19:47: controller.communication_radius: expected a number > 0 and <= 1e+06, "
        "found -0.5",
    ),
    (
        "communication-radius-text",
        edit("controller: {gain: 1.0}", "controller: {gain: 1.0, communication_radius: near}"),
        "s.yaml:19:47: controller.communication_radius: expected a number, found a string ('near')",
    ),
    (
        "species-communication-radius-zero",
        edit(
            "rabbit: {terrains: [ground]}", "rabbit: {terrains: [ground], communication_radius: 0}"
        ),
        "s.yaml:10:54: species.rabbit.communication_radius: expected a number > 0 and <= 1e+06, "
        "found 0",
    ),
    # missing keys
    (
        "missing-team",
        BASE.split("team:")[0] + "controller: {gain: 1.0}\n",
        "s.yaml:1:1: missing required key 'team'",
    ),
    (
        "missing-position",
        edit("{species: rabbit, position: [0.4, 0.6]}", "{species: rabbit}"),
        "s.yaml:17:5: team[0]: missing required key 'position'",
    ),
    (
        "missing-kind",
        edit("  kind: gaussian\n", ""),
        "s.yaml:13:3: density: missing required key 'kind' (one of gaussian, mixture, uniform, raster, moving)",
    ),
    (
        "missing-regions",
        edit('    regions:\n      - ["x >= 0"]\n', ""),
        "s.yaml:4:5: terrains[0]: missing required key 'regions' (or 'rest: true') in terrain 'ground'",
    ),
    # enums
    (
        "enum-partition",
        edit("  steps: 100", "  steps: 100\n  partition: capabel"),
        "s.yaml:25:14: simulation.partition: expected one of paper, capable, found 'capabel'; did you mean 'capable'?",
    ),
    (
        "enum-density-kind",
        edit("kind: gaussian", "kind: gauss"),
        "s.yaml:13:9: density.kind: expected one of gaussian, mixture, uniform, raster, moving, found 'gauss'; did you mean 'gaussian'?",
    ),
    # terrains
    (
        "terrain-overlap",
        edit("  - name: water\n", '  - name: mud\n    regions: ["y >= 0.5"]\n  - name: water\n'),
        re.compile(
            "s\\.yaml:7:5: terrains\\[1\\]: terrains 'ground' and 'mud' overlap, for example at \\(\\S+, \\S+\\) \\(area 0\\.8 m\\^2\\)"
        ),
    ),
    (
        "terrain-hole",
        edit("    rest: true", '    regions: ["x <= -0.5"]'),
        re.compile(
            "s\\.yaml:4:3: terrains: terrains 'ground', 'water' leave part of the arena uncovered, for example at \\(\\S+, \\S+\\) \\(area 1 m\\^2\\); add a terrain with 'rest: true'"
        ),
    ),
    (
        "terrain-no-area",
        region('"x >= 2"'),
        "s.yaml:6:9: terrains[0].regions[0]: terrain 'ground', region 0 (x >= 2) has no area in the arena",
    ),
    (
        "terrain-rest-no-area",
        region('"x >= -2"'),
        "s.yaml:8:11: terrains[1].rest: terrain 'water' ('the rest') has no area in the arena",
    ),
    (
        "terrain-both",
        edit("    rest: true", '    rest: true\n    regions: ["x < 0"]'),
        "s.yaml:9:14: terrains[1].regions: expected either 'regions' or 'rest: true', found both in terrain 'water'",
    ),
    (
        "terrain-duplicate",
        edit("  - name: water", "  - name: ground"),
        "s.yaml:7:11: terrains[1].name: expected a new terrain name, found 'ground' (terrains[0] has it)",
    ),
    (
        "terrain-two-rests",
        edit(
            '  - name: ground\n    regions:\n      - ["x >= 0"]', "  - name: ground\n    rest: true"
        ),
        "s.yaml:7:11: terrains[1].rest: expected one terrain with 'rest: true' at most, found another (terrains[0] is the rest of the arena)",
    ),
    (
        "terrain-too-wiggly",
        region('"sin(1000*x*y) >= 0"'),
        re.compile(
            "s\\.yaml:6:10: terrains\\[0\\]\\.regions\\[0\\]\\[0\\]: the terrain boundaries have more than 256 pieces on the geometry grid \\(found \\d+ so far\\); expected fewer, larger regions"
        ),
    ),
    (
        "terrain-bad-name",
        edit("  - name: water", "  - name: deep water"),
        "s.yaml:7:11: terrains[1].name: expected a name (1-64 letters, digits, '_' or '-', starting with a letter or '_'), found 'deep water'",
    ),
    # species
    (
        "species-unknown-terrain",
        edit("rabbit: {terrains: [ground]}", "rabbit: {terrains: [grond]}"),
        "s.yaml:10:23: species.rabbit.terrains[0]: expected one of the terrains (ground, water), found 'grond'; did you mean 'ground'?",
    ),
    (
        "species-terrain-twice",
        edit("rabbit: {terrains: [ground]}", "rabbit: {terrains: [ground, ground]}"),
        "s.yaml:10:31: species.rabbit.terrains[1]: expected each terrain once, found 'ground' twice",
    ),
    (
        "species-bad-name",
        edit("  rabbit: {terrains: [ground]}", "  rab+bit: {terrains: [ground]}"),
        "s.yaml:10:12: species.rab+bit: expected a name (1-64 letters, digits, '_' or '-', starting with a letter or '_'), found 'rab+bit'",
    ),
    (
        "species-none",
        edit(
            "species:\n  rabbit: {terrains: [ground]}\n  turtle: {terrains: [ground, water]}",
            "species: {}",
        ),
        "s.yaml:9:10: species: expected at least 1 species, found none",
    ),
    # team
    (
        "robot-outside",
        edit("[0.4, 0.6]", "[2.0, 0.0]"),
        "s.yaml:17:33: team[0].position: robot 0 (rabbit) at (2, 0) is outside the arena [-1.6, 1.6] x [-1, 1]",
    ),
    (
        "robot-wrong-terrain",
        edit("[0.4, 0.6]", "[-0.4, 0.6]"),
        "s.yaml:17:33: team[0].position: robot 0 (rabbit) at (-0.4, 0.6) is on terrain 'water' (water.1), which species 'rabbit' cannot use (it can use: ground)",
    ),
    (
        "robot-on-robot",
        edit("[-0.5, 0.2]", "[0.4, 0.6]"),
        "s.yaml:18:33: team[1].position: expected robots at least 1e-06 m apart, found robot 1 on top of robot 0 (0 m apart)",
    ),
    (
        "robot-unknown-species",
        edit("{species: rabbit, position: [0.4, 0.6]}", "{species: rabit, position: [0.4, 0.6]}"),
        "s.yaml:17:15: team[0].species: expected one of the species (rabbit, turtle), found 'rabit'; did you mean 'rabbit'?",
    ),
    (
        "robot-gain-negative",
        edit(
            "{species: rabbit, position: [0.4, 0.6]}",
            "{species: rabbit, position: [0.4, 0.6], gain: -1}",
        ),
        "s.yaml:17:51: team[0].gain: expected a number > 0, found -1",
    ),
    (
        "robot-position-nan",
        edit("[0.4, 0.6]", "[.nan, 0.6]"),
        "s.yaml:17:34: team[0].position[0]: expected a finite number, found .nan",
    ),
    # density
    (
        "density-uniform-negative",
        edit(
            "  kind: gaussian\n  mean: [0.0, 0.0]\n  covariance: [[0.3, 0.0], [0.0, 0.3]]",
            "  kind: uniform\n  value: -1.0",
        ),
        "s.yaml:14:10: density.value: expected a number > 0 and <= 1e+12, found -1.0",
    ),
    (
        "density-mean-inf",
        edit("mean: [0.0, 0.0]", "mean: [.inf, 0.0]"),
        "s.yaml:14:10: density.mean[0]: expected a finite number, found .inf",
    ),
    (
        "density-far-away",
        edit("mean: [0.0, 0.0]", "mean: [100.0, 0.0]"),
        "s.yaml:13:3: density: expected a density with mass in the arena, found a mass of 0 there, of 1 in all (is its mean far outside the arena?)",
    ),
    (
        "density-mixture-far",
        edit(
            "  kind: gaussian\n  mean: [0.0, 0.0]\n  covariance: [[0.3, 0.0], [0.0, 0.3]]",
            "  kind: mixture\n  components:\n    - {weight: 1.0, mean: [50.0, 0.0], covariance: [[0.3, 0.0], [0.0, 0.3]]}\n    - {weight: 3.0, mean: [0.0, -40.0], covariance: [[0.3, 0.0], [0.0, 0.3]]}",
        ),
        "s.yaml:13:3: density: expected a density with mass in the arena, found a mass of 0 there, of 4 in all (is its mean far outside the arena?)",
    ),
    (
        "density-mixture-weight-zero",
        edit(
            "  kind: gaussian\n  mean: [0.0, 0.0]\n  covariance: [[0.3, 0.0], [0.0, 0.3]]",
            "  kind: mixture\n  components:\n    - {weight: 0, mean: [0.0, 0.0], covariance: [[0.3, 0.0], [0.0, 0.3]]}",
        ),
        "s.yaml:15:16: density.components[0].weight: expected a number > 0 and <= 1e+12, found 0",
    ),
    (
        "density-not-pd",
        edit("[[0.3, 0.0], [0.0, 0.3]]", "[[0.3, 0.5], [0.5, 0.3]]"),
        "s.yaml:15:15: density.covariance: expected a positive-definite matrix (sxx > 0, syy > 0, determinant > 0), found [[0.3, 0.5], [0.5, 0.3]] (determinant -0.16)",
    ),
    (
        "density-not-symmetric",
        edit("[[0.3, 0.0], [0.0, 0.3]]", "[[0.3, 0.1], [0.0, 0.3]]"),
        "s.yaml:15:15: density.covariance: expected a symmetric matrix (sxy == syx), found [[0.3, 0.1], [0.0, 0.3]]",
    ),
    (
        "density-too-narrow",
        edit("[[0.3, 0.0], [0.0, 0.3]]", "[[1e-9, 0.0], [0.0, 0.3]]"),
        "s.yaml:15:15: density.covariance: expected standard deviations of at least 0.001 times the arena's longer side (0.0032 m), found 3.16e-05 m",
    ),
    # numbers
    (
        "dt-zero",
        edit("dt: 0.033", "dt: 0"),
        "s.yaml:23:7: simulation.dt: expected a number > 0, found 0",
    ),
    (
        "dt-negative",
        edit("dt: 0.033", "dt: -0.1"),
        "s.yaml:23:7: simulation.dt: expected a number > 0, found -0.1",
    ),
    (
        "gain-zero",
        edit("controller: {gain: 1.0}", "controller: {gain: 0}"),
        "s.yaml:19:20: controller.gain: expected a number > 0, found 0",
    ),
    (
        "speed-limit-zero",
        edit("speed_limit: 0.2", "speed_limit: 0.0"),
        "s.yaml:21:16: filter.speed_limit: expected a number > 0, found 0.0",
    ),
    (
        "arena-inf",
        edit("xmax: 1.6", "xmax: .inf"),
        "s.yaml:2:27: arena.xmax: expected a finite number, found .inf",
    ),
    (
        "arena-empty",
        edit("xmax: 1.6", "xmax: -1.6"),
        "s.yaml:2:27: arena.xmax: expected xmax >= xmin + 0.001 (an arena side at least 0.001 m long), found xmax -1.6 and xmin -1.6",
    ),
    (
        "tolerance-tiny",
        edit("name: base", "name: base\ngeometry: {tolerance: 1.0e-12}"),
        "s.yaml:2:23: geometry.tolerance: expected at least 1e-07 times the arena's longer side (3.2e-07 m), found 1e-12",
    ),
    (
        "huge-integer",
        edit("steps: 100", "steps: " + "9" * 400),
        "s.yaml:24:10: simulation.steps: expected an integer from 0 to 1000000, found 999999999999...(400 digits)",
    ),
    # limits
    (
        "steps-too-many",
        edit("steps: 100", "steps: 2000000"),
        "s.yaml:24:10: simulation.steps: expected an integer from 0 to 1000000, found 2000000",
    ),
    (
        "expression-too-long",
        region('"' + "x + " * 300 + 'x >= 0"'),
        "s.yaml:6:10: terrains[0].regions[0][0]: invalid inequality: expression is 1206 characters long; the limit is 1000",
    ),
    # injection payloads
    (
        "inject-import",
        region("\"__import__('os').system('ls') >= 0\""),
        "s.yaml:6:10: terrains[0].regions[0][0]: invalid inequality: unknown name '__import__' at column 1 of \"__import__('os').system('ls') >= 0\"; allowed names: x, y, pi, e, sin, cos, tan, exp, log, sqrt, abs, tanh, sinh, cosh, arctan",
    ),
    (
        "inject-attribute",
        region('"x.__class__.__bases__ >= 0"'),
        "s.yaml:6:10: terrains[0].regions[0][0]: invalid inequality: '.' is only allowed inside a number (no attribute access) at column 2 of \"x.__class__.__bases__ >= 0\"",
    ),
    (
        "inject-lambda",
        region('"(lambda: 1)() >= 0"'),
        "s.yaml:6:10: terrains[0].regions[0][0]: invalid inequality: unknown name 'lambda' at column 2 of \"(lambda: 1)() >= 0\"; allowed names: x, y, pi, e, sin, cos, tan, exp, log, sqrt, abs, tanh, sinh, cosh, arctan",
    ),
    (
        "inject-comprehension",
        region('"[c for c in ().__class__.__base__.__subclasses__()] >= 0"'),
        "s.yaml:6:10: terrains[0].regions[0][0]: invalid inequality: '[' is not supported; group with '(' and ')' at column 1 of \"[c for c in ().__class__.__base__.__subclasses__()] >= 0\"",
    ),
    (
        "inject-power-tower",
        region('"9**9**9 >= 0"'),
        "s.yaml:6:10: terrains[0].regions[0][0]: invalid inequality: exponent 387420489 of '**' exceeds 64 in absolute value at column 2 of \"9**9**9 >= 0\"",
    ),
    (
        "inject-deep-nesting",
        region('"' + "(" * 200 + "x" + ")" * 200 + ' >= 0"'),
        's.yaml:6:10: terrains[0].regions[0][0]: invalid inequality: expression nested more than 50 levels deep at column 51 of "(((((((((((((((((((((((((((((((((((((((((((((((((((((((((((((((((((((((((((((..."',
    ),
]

CSV_CASES = [
    (
        "csv-missing-header",
        "rabbit,0.4,0.6\n",
        "team.csv:1: expected the header species,x,y (optionally gain, heading), found 'rabbit,0.4,0.6'",
    ),
    (
        "csv-bad-number",
        "species,x,y\nrabbit,abc,0.6\n",
        "team.csv:2: column 'x': expected a number, found 'abc'",
    ),
    (
        "csv-nan",
        "species,x,y\nrabbit,0.4,nan\n",
        "team.csv:2: column 'y': expected a finite number, found 'nan'",
    ),
    (
        "csv-inf",
        "species,x,y\nrabbit,0.4,-inf\n",
        "team.csv:2: column 'y': expected a finite number, found '-inf'",
    ),
    (
        "csv-field-count",
        "species,x,y\nrabbit,0.4,0.6\nturtle,0.5\n",
        "team.csv:3: expected 3 fields (species,x,y), found 2",
    ),
    ("csv-empty", "", "team.csv: team file is empty; expected the header species,x,y"),
    ("csv-header-only", "species,x,y\n", "team.csv: team file has no robots (only a header)"),
    (
        "csv-repeated-column",
        "species,x,y,x\nrabbit,0.4,0.6,0.7\n",
        "team.csv:1: expected the header species,x,y (optionally gain, heading), found 'species,x,y,x'",
    ),
    (
        "csv-gain-zero",
        "species,x,y,gain\nrabbit,0.4,0.6,0\n",
        "team.csv:2: column 'gain': expected a number > 0, found '0'",
    ),
    (
        "csv-heading-too-big",
        "species,x,y,heading\nrabbit,0.4,0.6,45\n",
        "team.csv:2: column 'heading': expected radians from -10 to 10, found '45'",
    ),
    (
        "csv-heading-nan",
        "species,heading,x,y\nrabbit,nan,0.4,0.6\n",
        "team.csv:2: column 'heading': expected a finite number, found 'nan'",
    ),
    (
        "csv-empty-species",
        "species,x,y\n,0.4,0.6\n",
        "team.csv:2: column 'species': expected a species name, found nothing",
    ),
    (
        "csv-unknown-species",
        "species,x,y\nrabit,0.4,0.6\n",
        "team.csv:2: robot 0 has unknown species 'rabit' (species: rabbit, turtle); did you mean 'rabbit'?",
    ),
    (
        "csv-wrong-terrain",
        "species,x,y\nturtle,-0.5,0.2\nrabbit,-0.4,0.6\n",
        "team.csv:3: robot 1 (rabbit) at (-0.4, 0.6) is on terrain 'water' (water.1), which species 'rabbit' cannot use (it can use: ground)",
    ),
    (
        "csv-on-top",
        "species,x,y\nrabbit,0.4,0.6\n\nturtle,0.4,0.6\n",
        "team.csv:4: robot 1 is on top of robot 0 (0 m apart; robots must be at least 1e-06 m apart)",
    ),
    (
        "csv-outside",
        "species,x,y\nturtle,0.4,5\n",
        "team.csv:2: robot 0 (turtle) at (0.4, 5) is outside the arena [-1.6, 1.6] x [-1, 1]",
    ),
]


def _check(message: str, expected: str | re.Pattern[str]) -> None:
    if isinstance(expected, str):
        assert message == expected
    else:
        assert expected.fullmatch(message), message


def test_the_table_is_large_and_distinct() -> None:
    ids = [c[0] for c in YAML_CASES + CSV_CASES]
    assert len(ids) >= 40
    assert len(set(ids)) == len(ids)
    for table in (YAML_CASES, CSV_CASES):
        inputs = [c[1] for c in table]
        assert len(set(inputs)) == len(inputs)


@pytest.mark.parametrize(
    ("text", "expected"), [c[1:] for c in YAML_CASES], ids=[c[0] for c in YAML_CASES]
)
def test_bad_scenario(text: str, expected: str | re.Pattern[str]) -> None:
    with pytest.raises(ScenarioError) as info:
        load_checked(text)
    _check(str(info.value), expected)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("text", "expected"), [c[1:] for c in CSV_CASES], ids=[c[0] for c in CSV_CASES]
)
def test_bad_team_csv(
    text: str,
    expected: str | re.Pattern[str],
    base_scenario: Scenario,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(tmp_path)
    Path("team.csv").write_text(text, encoding="utf-8")
    with pytest.raises(ScenarioError) as info:
        base_scenario.with_team(read_team_csv("team.csv")).locate_team()
    _check(str(info.value), expected)


def test_missing_team_file(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError) as info:
        read_team_csv(tmp_path / "nope.csv")
    assert str(info.value) == f"{tmp_path / 'nope.csv'}: team file does not exist"


def test_team_too_large(base_scenario: Scenario) -> None:
    n = LIMITS["robots"] + 1
    team = [RobotSpec("turtle", (-1.5 + 3.0 * i / n, 0.0)) for i in range(n)]
    with pytest.raises(ScenarioError, match=rf"^at most {LIMITS['robots']} robots, found {n}$"):
        base_scenario.with_team(team)


def test_robot_spec_validates_itself() -> None:
    with pytest.raises(ScenarioError, match=r"^t\.csv:2: a robot's gain must be a positive"):
        RobotSpec("rabbit", (0.0, 0.0), gain=0.0, where="t.csv:2")
    with pytest.raises(
        ScenarioError, match=r"^a robot's position must be finite, got \(nan, 0\.0\)"
    ):
        RobotSpec("rabbit", (float("nan"), 0.0))
    with pytest.raises(ScenarioError, match=r"^a robot's position must be two numbers"):
        RobotSpec("rabbit", (1.0,))  # type: ignore[arg-type]
