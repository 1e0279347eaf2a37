"""Taichi's Python front end made cheaper, with the same results.

Taichi 1.7.4 turns each kernel into its intermediate representation in Python in every
process, even when its offline cache holds the compiled kernel (the cache is keyed by that
representation, so it saves only the code generation), and it inlines every ``@ti.func`` at
each call, reading the function's source again each time. What it does per kernel, per
function and per expression is answered here at less cost (docs/architecture.md, Runtime):

- the test, as a kernel or function is decorated, of whether it is defined in a class body
  (:func:`_plain_class_test`): Taichi's own modules decorate about a hundred functions as
  ``import taichi`` runs, so this is put in place as soon as Taichi's ``kernel_impl`` has
  loaded, before they do (:func:`install`);
- the source lookup of a kernel or function each time it is compiled or inlined
  (:func:`_remembered_sources`), and the re-wrapping of its lines (:func:`_remembered_wraps`);
- the error-message snippet formatted for every expression compiled
  (:func:`_plain_source_positions`).

The names replaced are private names of the pinned Taichi 1.7.4 (pyproject.toml); with any
other version nothing is replaced. This module never imports Taichi itself (the scene layer
imports the physics package without loading it): it works on Taichi's modules once they are
loaded (``sys.modules``).
"""

from __future__ import annotations

import functools
import importlib.abc
import inspect
import linecache
import sys

#: the Taichi whose private names are replaced here
PINNED = (1, 7, 4)
#: the Taichi module that defines the decorators and the lookups replaced here
KERNEL_IMPL = "taichi.lang.kernel_impl"
#: Taichi 1.7.4's class-body test and its patterns (``kernel_impl``), by name
TAICHI_CLASS_TEST, TAICHI_CLASS_PATTERNS = "_inside_class", "_KERNEL_CLASS_STACKFRAME_STMT_RES"
#: Taichi 1.7.4's source lookups, as ``kernel_impl`` names them
TAICHI_SOURCE_LOOKUPS = ("getsourcelines", "getsourcefile")
#: distinct source lines (and function sources) whose wrapping is remembered: more than the
#: package's and Taichi's kernels and functions hold
REMEMBERED_WRAPS = 1 << 14
#: the module of Taichi's per-expression source positions
TAICHI_AST_CONTEXT = "taichi.lang.ast.ast_transformer_utils"

#: Taichi's own functions where this module replaced them (the tests compare the two)
taichis_own: dict = {}


def _taichi_version() -> tuple | None:
    core = getattr(sys.modules.get("taichi._lib"), "core", None)  # Taichi's C++ module
    try:
        return (core.get_version_major(), core.get_version_minor(),
                core.get_version_patch())
    except AttributeError:  # not loaded, or another layout than 1.7.4's
        return None


def _plain_class_test(kernel_impl) -> None:
    """Make Taichi's test of whether a kernel or function is defined in a class body read
    that frame's current source line from ``linecache`` directly. Taichi 1.7.4 makes the test
    for every ``@ti.kernel`` and ``@ti.func`` as it is decorated, through
    ``inspect.getframeinfo``, whose ``inspect.getmodule`` walks every loaded module on each
    call (nearly a thousand once scipy and the scene are loaded). The line read and the test
    made of it are Taichi's (the frame's line matched against Taichi's own patterns)."""
    patterns = getattr(kernel_impl, TAICHI_CLASS_PATTERNS, None)
    original = getattr(kernel_impl, TAICHI_CLASS_TEST, None)
    if patterns is None or original is None:
        return

    def inside_class(level_of_class_stackframe):
        frame = inspect.currentframe()
        for _ in range(level_of_class_stackframe):
            frame = frame.f_back if frame is not None else None
        if frame is None:
            return False
        line = linecache.getline(frame.f_code.co_filename, frame.f_lineno).strip()
        return any(p.match(line) for p in patterns)

    taichis_own[TAICHI_CLASS_TEST] = original
    setattr(kernel_impl, TAICHI_CLASS_TEST, inside_class)


def _per_code(lookup, handed_out):
    """``lookup(obj)`` remembered per function code object (which fixes a function's file and
    first line, hence the answer); ``handed_out`` makes what each call returns of the
    remembered answer. Objects without code are looked up each time."""
    known: dict = {}

    def remembered(obj):
        code = getattr(obj, "__code__", None)
        if code is None:
            return lookup(obj)
        if code not in known:
            known[code] = lookup(obj)
        return handed_out(known[code])

    return remembered


def _remembered_sources(kernel_impl) -> None:
    """Make Taichi's source lookups of a kernel or function (its file, its source lines and
    first line) remember their answer for each function's code. Taichi 1.7.4 looks them up
    each time it compiles a kernel and each time a kernel calls a ``@ti.func`` (functions
    are inlined: one the force kernels call at twenty places is looked up twenty times), and
    each lookup walks every loaded module (``inspect.getmodule``) and tokenises the
    function's source again. A function's code object fixes its file and first line, hence
    the answer; the lines are handed out as a fresh list each time, as Taichi's are."""
    lines_of, file_of = (getattr(kernel_impl, name, None) for name in TAICHI_SOURCE_LOOKUPS)
    if lines_of is None or file_of is None:
        return
    # the lines as a fresh list each time: Taichi's front end may change the list it is given
    getsourcelines = _per_code(lines_of, lambda found: (list(found[0]), found[1]))
    getsourcefile = _per_code(file_of, lambda found: found)

    taichis_own.update(getsourcelines=lines_of, getsourcefile=file_of)
    kernel_impl.getsourcelines = getsourcelines
    kernel_impl.getsourcefile = getsourcefile


class _RememberedWraps:
    """``textwrap`` as ``kernel_impl`` uses it, with ``fill`` and ``dedent`` remembered per
    argument (both are functions of their arguments alone); anything else is textwrap's."""

    def __init__(self, module):
        self.module = module
        self.fill = functools.lru_cache(maxsize=REMEMBERED_WRAPS)(module.fill)
        self.dedent = functools.lru_cache(maxsize=REMEMBERED_WRAPS)(module.dedent)

    def __getattr__(self, name):
        return getattr(self.module, name)


def _remembered_wraps(kernel_impl) -> None:
    """Make Taichi's re-wrapping of a function's source remember its answer. Taichi 1.7.4
    passes every source line of a kernel or function through ``textwrap.fill`` (width 9999:
    tabs expanded, whitespace runs joined) and the function through ``textwrap.dedent`` each
    time it compiles or inlines it, a few thousand lines for the force kernels."""
    module = getattr(kernel_impl, "textwrap", None)
    if module is None or not hasattr(module, "fill") or not hasattr(module, "dedent"):
        return
    taichis_own["textwrap"] = module
    kernel_impl.textwrap = _RememberedWraps(module)


def _plain_source_positions() -> None:
    """Make Taichi's front end record a kernel expression's source position as file, line and
    function only. For every expression of every kernel it compiles, Taichi 1.7.4 formats an
    error-message snippet (the source line wrapped to 80 columns with a caret underline,
    ``ASTTransformerContext.get_pos_info``) that is read only if that kernel fails to
    compile. A compile error still names the file, line and kernel."""
    context = getattr(sys.modules.get(TAICHI_AST_CONTEXT), "ASTTransformerContext", None)
    if context is None or not hasattr(context, "get_pos_info"):
        return

    def position(self, node) -> str:
        return (f'File "{self.file}", line {node.lineno + self.lineno_offset}, '
                f"in {self.func.func.__name__}:\n")

    context.get_pos_info = position


def _apply(kernel_impl) -> None:
    """The replacements, in a Taichi whose ``kernel_impl`` has just loaded."""
    if taichis_own or _taichi_version() != PINNED:
        return
    _plain_class_test(kernel_impl)
    _remembered_sources(kernel_impl)
    _remembered_wraps(kernel_impl)
    _plain_source_positions()


class _ThenApply(importlib.abc.Loader):
    """The loader of Taichi's ``kernel_impl``, which applies :func:`_apply` as soon as that
    module has run (and leaves the module with its own loader)."""

    def __init__(self, loader):
        self.loader = loader

    def create_module(self, spec):
        return self.loader.create_module(spec)

    def exec_module(self, module):
        module.__loader__ = module.__spec__.loader = self.loader
        self.loader.exec_module(module)
        _apply(module)


class _WhenTaichiLoads(importlib.abc.MetaPathFinder):
    """Finds Taichi's ``kernel_impl`` as the other finders do, with :class:`_ThenApply` as
    its loader; once only."""

    def find_spec(self, fullname, path=None, target=None):
        if fullname != KERNEL_IMPL:
            return None
        if self in sys.meta_path:
            sys.meta_path.remove(self)
        for finder in sys.meta_path:
            find = getattr(finder, "find_spec", None)
            spec = find(fullname, path, target) if find is not None else None
            if spec is not None:
                if spec.loader is not None and hasattr(spec.loader, "exec_module"):
                    spec.loader = _ThenApply(spec.loader)
                return spec
        return None


def install() -> None:
    """Apply the replacements now if Taichi is loaded, else as soon as it loads (before its
    own modules define their functions)."""
    kernel_impl = sys.modules.get(KERNEL_IMPL)
    if kernel_impl is not None:
        _apply(kernel_impl)
    elif not any(isinstance(f, _WhenTaichiLoads) for f in sys.meta_path):
        sys.meta_path.insert(0, _WhenTaichiLoads())
