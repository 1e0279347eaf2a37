"""Start-up: the package and the command line import nothing a run does not need; Taichi's
front end is made cheaper before Taichi's own modules define their functions
(physics/taichi_front_end.py), and what it replaces answers as Taichi's own."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import taichi as ti

from taichi_cage.physics import taichi_front_end

ROOT = Path(__file__).resolve().parents[1]
#: imported only by the commands that draw or distribute (render, plot, sweep on Ray)
UNNEEDED = ("matplotlib", "open3d", "ray")


def _imported_after(code: str) -> set[str]:
    """The top-level packages loaded in a fresh interpreter after running ``code``."""
    probe = code + "\nimport sys, json\nprint(json.dumps(sorted({m.split('.')[0] for m in " \
                   "sys.modules})))"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", probe], env=env, cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout
    return set(json.loads(out.strip().splitlines()[-1]))


def test_the_package_and_the_command_line_import_no_drawing_or_cluster_modules():
    loaded = _imported_after("import taichi_cage\nimport taichi_cage.cli")
    assert not loaded & set(UNNEEDED)
    assert "taichi" not in _imported_after("import taichi_cage")  # until a scene is solved


def test_a_steady_runs_modules_import_no_drawing_or_spatial_modules():
    """What ``taichi-cage run`` of a steady scene imports before its first step (scipy's
    spatial trees and the contact kernels serve only nets in contact)."""
    probe = ("import taichi_cage.run, taichi_cage.solvers.newton, taichi_cage.physics.system\n"
             "import sys\n"
             "assert 'scipy.spatial' not in sys.modules, 'scipy.spatial'\n"
             "assert 'taichi_cage.physics.forces.contact' not in sys.modules, 'contact'")
    loaded = _imported_after(probe)
    assert not loaded & set(UNNEEDED)


def test_the_class_body_test_answers_as_taichis_own(monkeypatch):
    from taichi.lang import kernel_impl

    original = taichi_front_end.taichis_own.get(taichi_front_end.TAICHI_CLASS_TEST)
    if original is None:  # another Taichi version: its own test is in place
        return
    answers = []

    def both(level_of_class_stackframe):
        ours = runtime_test(level_of_class_stackframe + 1)
        theirs = original(level_of_class_stackframe + 1)
        answers.append((ours, theirs))
        return theirs

    name = taichi_front_end.TAICHI_CLASS_TEST
    runtime_test = getattr(kernel_impl, name)
    monkeypatch.setattr(kernel_impl, name, both)

    @ti.data_oriented
    class Held:
        @ti.kernel
        def k(self):
            pass

        @ti.func
        def f(self):
            pass

    @ti.kernel
    def free():
        pass

    @ti.func
    def free_func():
        pass

    assert answers == [(True, True), (True, True), (False, False), (False, False)]
    Held().k()  # a class kernel taken for a free one fails here (and the reverse below)
    free()


def _run_program(tmp_path, text: str) -> dict:
    """The JSON the program ``text`` prints last, run as a file in a fresh interpreter (Taichi
    reads a kernel's source from its file)."""
    program = tmp_path / "probe.py"
    program.write_text(text)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    done = subprocess.run([sys.executable, str(program)], env=env, cwd=ROOT, timeout=300,
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


#: counts the calls of Taichi's slow lookups by what they look up: ``inspect.getframeinfo``
#: (Taichi's own class-body test, on decorating) and ``inspect.getsourcelines`` (its source
#: lookup, on compiling or inlining), before anything imports Taichi
_COUNTING = """
import collections, inspect, json
calls = collections.Counter()
def counted(name, original):
    def wrapper(obj, *args, **kwargs):
        calls[name if name == "getframeinfo" else getattr(obj, "__qualname__", "?")] += 1
        return original(obj, *args, **kwargs)
    return wrapper
inspect.getframeinfo = counted("getframeinfo", inspect.getframeinfo)
inspect.getsourcelines = counted("getsourcelines", inspect.getsourcelines)
import textwrap
wraps = collections.Counter()
def counted_fill(text, *args, **kwargs):
    wraps[text] += 1
    return textwraps_fill(text, *args, **kwargs)
textwraps_fill, textwrap.fill = textwrap.fill, counted_fill
"""


def test_taichis_decorations_never_take_its_slow_class_test(tmp_path):
    """Importing what a run imports (and the other solvers) decorates a few hundred Taichi
    kernels and functions, Taichi's own among them, each tested for a class body as it is
    decorated: none through ``inspect.getframeinfo`` (its walk of every loaded module)."""
    program = _COUNTING + (
        "import taichi_cage.cli, taichi_cage.run\n"
        "import taichi_cage.solvers.newton, taichi_cage.solvers.explicit\n"
        "import taichi_cage.solvers.relaxation, taichi_cage.solvers.implicit\n"
        "import taichi\n"
        "print(json.dumps({'getframeinfo': calls['getframeinfo'],\n"
        "                  'pinned': taichi.__version__ == (1, 7, 4)}))\n")
    found = _run_program(tmp_path, program)
    if found["pinned"]:
        assert found["getframeinfo"] == 0


def test_a_function_inlined_at_several_calls_has_its_source_read_once(tmp_path):
    """A ``@ti.func`` that a kernel calls at three places is inlined three times; its source
    is read from its file once, each of its lines wrapped once."""
    program = _COUNTING + (
        "import taichi as ti\n"
        "from taichi_cage.physics import runtime\n"
        "runtime.init()\n"
        "f = ti.field(float, 4)\n"
        "@ti.func\n"
        "def twice(a):\n"
        "    return 2.0 * a\n"
        "@ti.kernel\n"
        "def fill():\n"
        "    for i in f:\n"
        "        f[i] = twice(i) + twice(twice(1.0))\n"
        "fill()\n"
        "print(json.dumps({'reads': calls['twice'], 'value': f[3],\n"
        "                  'wraps': max(wraps[l] for l in inspect.getsource(twice.func.func)"
        ".splitlines(keepends=True)),\n"
        "                  'pinned': ti.__version__ == (1, 7, 4)}))\n")
    found = _run_program(tmp_path, program)
    assert found["value"] == 2.0 * 3 + 4.0
    if found["pinned"]:
        assert found["reads"] == 1
        assert found["wraps"] == 1


def test_the_remembered_sources_are_taichis_own():
    """The file, lines and first line of a function as Taichi's own lookups give them, the
    lines a fresh list each time (Taichi's front end may change the list it is given)."""
    from taichi.lang import kernel_impl

    from taichi_cage.physics.forces import drag

    own = taichi_front_end.taichis_own
    if not own:  # another Taichi version: its own lookups are in place
        return
    fn = drag.bar_drag.func.func  # the Python function behind a @ti.func
    first = kernel_impl.getsourcelines(fn)
    assert first == own["getsourcelines"](fn)
    first[0].append("changed")
    assert kernel_impl.getsourcelines(fn) == own["getsourcelines"](fn)
    assert kernel_impl.getsourcefile(fn) == own["getsourcefile"](fn)
