"""No compiled kernel calls another file's compiled function directly.

numba keeps a kernel's on-disk cache (``cache=True``) keyed on the kernel's own source file.
A kernel that calls (or names) another file's ``@njit`` function directly compiles a copy of
that function into its own cache entry, and the copy goes stale, silently, when only the other
file is edited. So kernels reach other files' kernels only through first-class function
pointers: explicitly typed entry points passed in as arguments (see
:mod:`motorlearn.loop.kernel`).

The check parses every module of the package with :mod:`ast`, finds the compiled functions
(decorated with ``njit`` / ``jit`` / ``numba.njit`` ..., with or without arguments, or made
by ``f = njit(...)(g)``), resolves each name a compiled function reads through its module's
imports (relative ones, aliases, re-exports through ``__init__``), and reports every name
that is a compiled function defined in another module of the package.
"""

from __future__ import annotations

import ast
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

import motorlearn

ROOT = Path(motorlearn.__file__).parent

_COMPILERS = {"njit", "jit", "generated_jit"}


@dataclass
class _Module:
    name: str
    path: Path
    tree: ast.Module
    imports: dict[str, str] = field(default_factory=dict)
    """Local name → the dotted name it is bound to (``mod`` or ``mod.attr``)."""
    numba_names: set[str] = field(default_factory=set)
    """Local names of numba's compilers (``njit``, ``jit``, aliases)."""
    numba_modules: set[str] = field(default_factory=set)
    """Local names bound to the numba module (``numba``, ``nb``)."""
    compiled: dict[str, ast.AST] = field(default_factory=dict)
    """Module-level compiled functions, by name."""
    defined: set[str] = field(default_factory=set)
    """Every name bound at module level by a def, class or assignment."""


def _module_name(path: Path, root: Path, package: str) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join([package, *parts])


def _is_compiler(node: ast.expr, mod: _Module) -> bool:
    """``njit``, ``numba.njit``, ``nb.jit``, or a call of one (``njit(sig, cache=True)``)."""
    if isinstance(node, ast.Call):
        node = node.func
    if isinstance(node, ast.Name):
        return node.id in mod.numba_names
    if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name):
        return node.attr in _COMPILERS and node.value.id in mod.numba_modules
    return False


def _is_compiled_def(node: ast.AST, mod: _Module) -> bool:
    return isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and any(
        _is_compiler(d, mod) for d in node.decorator_list
    )


def _compiled_assignment(node: ast.AST, mod: _Module) -> str | None:
    """``name = njit(...)(func)`` or ``name = njit(func)`` at module level → name."""
    if not (isinstance(node, ast.Assign) and len(node.targets) == 1):
        return None
    target, value = node.targets[0], node.value
    if not (isinstance(target, ast.Name) and isinstance(value, ast.Call)):
        return None
    if _is_compiler(value.func, mod) or (
        isinstance(value.func, ast.Call) and _is_compiler(value.func.func, mod)
    ):
        return target.id
    return None


def _load(path: Path, name: str) -> _Module:
    mod = _Module(name, path, ast.parse(path.read_text(), filename=str(path)))
    is_pkg = path.name == "__init__.py"
    package = name if is_pkg else name.rpartition(".")[0]
    for node in ast.walk(mod.tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == "numba":
                    mod.numba_modules.add(a.asname or "numba")
                if a.asname:
                    mod.imports[a.asname] = a.name
                else:
                    top = a.name.split(".")[0]
                    mod.imports[top] = top
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                src = ".".join(base + ([node.module] if node.module else []))
            else:
                src = node.module or ""
            for a in node.names:
                local = a.asname or a.name
                if src.split(".")[0] == "numba" and a.name in _COMPILERS:
                    mod.numba_names.add(local)
                mod.imports[local] = f"{src}.{a.name}"
    for node in mod.tree.body:
        if _is_compiled_def(node, mod):
            mod.compiled[node.name] = node
        elif (target := _compiled_assignment(node, mod)) is not None:
            mod.compiled[target] = node
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            mod.defined.add(node.name)
        elif isinstance(node, ast.Assign | ast.AnnAssign | ast.AugAssign):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for t in targets:
                mod.defined |= {n.id for n in ast.walk(t) if isinstance(n, ast.Name)}
    return mod


def load_package(root: Path, package: str) -> dict[str, _Module]:
    """Every module under ``root`` (the directory of ``package``), by dotted name."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        name = _module_name(path, root, package)
        out[name] = _load(path, name)
    return out


def _resolve(dotted: str, modules: dict[str, _Module], depth: int = 0) -> tuple[str, str] | None:
    """(module, function) where ``dotted`` is defined as a compiled function, following
    imports and re-exports; None if it is not one of the package's compiled functions."""
    if depth > 20:
        return None
    parts = dotted.split(".")
    for i in range(len(parts) - 1, 0, -1):
        mod_name = ".".join(parts[:i])
        if mod_name not in modules:
            continue
        mod = modules[mod_name]
        head, rest = parts[i], parts[i + 1 :]
        if not rest and head in mod.compiled:
            return mod_name, head
        if head in mod.imports:
            return _resolve(".".join([mod.imports[head], *rest]), modules, depth + 1)
        if f"{mod_name}.{head}" in modules and rest:
            continue  # a submodule: the longer prefix was tried first
        return None
    return None


def _local_names(func: ast.AST) -> set[str]:
    """Names bound inside ``func`` (arguments, assignments, loop targets, nested defs)."""
    names: set[str] = set()
    for node in ast.walk(func):
        if isinstance(node, ast.arguments):
            for a in [*node.posonlyargs, *node.args, *node.kwonlyargs]:
                names.add(a.arg)
            for a in (node.vararg, node.kwarg):
                if a is not None:
                    names.add(a.arg)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store | ast.Del):
            names.add(node.id)
        elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and node is not func:
            names.add(node.name)
    return names


def _dotted(node: ast.expr) -> str | None:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        inner = _dotted(node.value)
        return None if inner is None else f"{inner}.{node.attr}"
    return None


def _compiled_functions(mod: _Module) -> list[tuple[str, ast.AST]]:
    """Every compiled function of ``mod``, also those made inside factories."""
    out = [(n, f) for n, f in mod.compiled.items()]
    seen = {id(f) for _, f in out}
    for node in ast.walk(mod.tree):
        if _is_compiled_def(node, mod) and id(node) not in seen:
            out.append((node.name, node))
    return out


def _bodies(func: ast.AST, mod: _Module) -> list[ast.AST]:
    """The code a compiled function runs: its def, or what ``njit(...)(...)`` compiles."""
    if not isinstance(func, ast.Assign):
        return [func]
    defs = {n.name: n for n in mod.tree.body if isinstance(n, ast.FunctionDef)}
    out = []
    for a in func.value.args:  # type: ignore[attr-defined]
        out.append(defs.get(a.id, a) if isinstance(a, ast.Name) else a)
    return out


def cross_file_calls(modules: dict[str, _Module]) -> list[str]:
    """One line per compiled function that reads another module's compiled function:
    ``file: function → callee (module.function)``."""
    found = []
    for mod in modules.values():
        for fname, func in _compiled_functions(mod):
            body = _bodies(func, mod)
            local = set().union(*(_local_names(b) for b in body))
            for b in body:
                nodes = b.body if isinstance(b, ast.FunctionDef | ast.AsyncFunctionDef) else [b]
                for stmt in nodes:
                    for node in ast.walk(stmt):
                        if not isinstance(node, ast.Name | ast.Attribute):
                            continue
                        if not isinstance(node.ctx, ast.Load):
                            continue
                        dotted = _dotted(node)
                        if dotted is None:
                            continue
                        root = dotted.split(".")[0]
                        if root in local or root not in mod.imports:
                            continue
                        qual = ".".join([mod.imports[root], *dotted.split(".")[1:]])
                        target = _resolve(qual, modules)
                        if target is not None and target[0] != mod.name:
                            found.append(
                                f"{mod.path}: {fname} → {dotted} ({target[0]}.{target[1]})"
                            )
    return sorted(set(found))


def _relative(line: str) -> str:
    return line.replace(str(ROOT.parent) + "/", "")


_LWPR_LAYOUT = "motorlearn/lwpr/_kernels.py: {} → {} (motorlearn.lwpr._layout.{})"
KNOWN = {
    _LWPR_LAYOUT.format(caller, callee, callee)
    for caller, callees in (
        ("_predict_one", ("field_bases", "field_strides")),
        ("_predict_rows", ("field_bases", "field_strides")),
        ("jacobian_kernel", ("field_bases", "field_strides")),
        ("mirror_rebuild", ("field_bases", "field_strides")),
        ("rf_move", ("field_bases", "field_strides", "rf_offsets")),
        ("submodel_update", ("field_bases", "field_strides")),
    )
    for callee in callees
}
"""Direct calls not yet routed: LWPR's kernels read the record layout of ``lwpr/_layout.py``
(offsets and strides of the receptive-field record) directly, so an edit of ``_layout.py``
alone leaves their cache stale. Listed exactly: the test fails when one is removed (drop it
here) as when a new one appears."""


def test_no_compiled_function_calls_another_files_compiled_function():
    found = [_relative(x) for x in cross_file_calls(load_package(ROOT, "motorlearn"))]
    assert not KNOWN - set(found), f"no longer found, drop from KNOWN: {sorted(KNOWN - set(found))}"
    found = [x for x in found if x not in KNOWN]
    assert not found, (
        "compiled functions that call another file's compiled function directly (their cache "
        "goes stale when only the callee's file changes; pass an explicitly typed entry point "
        "as a first-class function, or move the callee):\n" + "\n".join(found)
    )


def test_the_check_sees_the_packages_kernels():
    """The check reads what it must: the loop, the plant, the learners' kernels."""
    modules = load_package(ROOT, "motorlearn")
    compiled = {f"{m.name}.{f}" for m in modules.values() for f, _ in _compiled_functions(m)}
    for name in (
        "motorlearn.loop.kernel.movement_steps",
        "motorlearn.simulation.plant.plant_step_entry",
        "motorlearn.control.pd.pd_torque_entry",
        "motorlearn.arm.two_link.arm_fk",
        "motorlearn.mosaic.softmax.mosaic_feedforward",
        "motorlearn.lwpr._kernels.update_kernel",
    ):
        assert name in compiled, name
    assert len(compiled) > 80


def _synthetic(tmp_path: Path, files: dict[str, str]) -> list[str]:
    root = tmp_path / "pkg"
    for rel, text in files.items():
        p = root / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(textwrap.dedent(text))
    return [x.replace(str(tmp_path) + "/", "") for x in cross_file_calls(load_package(root, "pkg"))]


_CALLEE = """
    from numba import njit, types

    @njit(cache=True, inline="always")
    def f(x):
        return 2.0 * x

    @njit(types.float64(types.float64), cache=True)
    def f_entry(x):
        return f(x)
"""


def test_the_check_flags_a_direct_cross_file_call(tmp_path):
    found = _synthetic(
        tmp_path,
        {
            "__init__.py": "from pkg.sub.a import f as reexported\n",
            "sub/__init__.py": "",
            "sub/a.py": _CALLEE,
            "b.py": """
                import numba as nb
                from numba import njit
                from pkg.sub.a import f
                from .sub import a as amod
                import pkg.sub.a
                from . import reexported

                @njit
                def direct(x):
                    return f(x)

                @nb.njit(cache=True)
                def through_alias(x):
                    return amod.f_entry(x)

                @njit(cache=True)
                def through_package(x):
                    return pkg.sub.a.f(x) + reexported(x)

                def factory():
                    @njit(cache=True)
                    def inner(x):
                        return f(x)
                    return inner

                late = njit(cache=True)(lambda x: f(x))

                @njit(cache=True)
                def through_pointer(fp, x):
                    return fp[0](x)

                @njit(cache=True)
                def local_shadow(f, x):
                    return f(x)

                def plain_python(x):
                    return f(x)
            """,
        },
    )
    assert found == [
        "pkg/b.py: direct → f (pkg.sub.a.f)",
        "pkg/b.py: inner → f (pkg.sub.a.f)",
        "pkg/b.py: late → f (pkg.sub.a.f)",
        "pkg/b.py: through_alias → amod.f_entry (pkg.sub.a.f_entry)",
        "pkg/b.py: through_package → pkg.sub.a.f (pkg.sub.a.f)",
        "pkg/b.py: through_package → reexported (pkg.sub.a.f)",
    ]


def test_the_check_accepts_calls_within_a_file_and_through_pointers(tmp_path):
    found = _synthetic(
        tmp_path,
        {
            "__init__.py": "",
            "a.py": _CALLEE,
            "b.py": """
                from numba import njit
                from pkg.a import f_entry

                @njit(cache=True)
                def g(x):
                    return 3.0 * x

                @njit(cache=True)
                def h(fp, x):
                    return fp[0](x) + g(x)

                ENTRY = (f_entry,)

                def run(x):
                    return h(ENTRY, x)
            """,
        },
    )
    assert found == []
