"""Compiled templates: a plain Python function compiled with its free names bound to other compiled parts.

The wiring of a compiled loop calls functions chosen at run time (the user's plant, a controller's
kernel), so it is compiled for each set of them. numba cannot cache closures, and compiling the wiring
takes seconds, so each piece of wiring is a plain Python *template* whose free names are bound by
:func:`instantiate`, under a name that carries a hash of what was bound (see :func:`_identity`) and of the
time stamps of the kernel files it inlines. numba then caches every instantiation on disk like any
module-level function; a new process loads it in milliseconds. An instance binding anything that cannot
be identified this way (a numba function compiled without ``cache=True``, a closure over an array) is
compiled without a disk cache, in every process.

Used by :mod:`pptc.compiled` (the closed loop of :func:`pptc.simulate`) and by the attitude loop of
``scenarios``; it imports only numba (no scipy), so a caller that does not simulate ODEs stays light.
"""

from __future__ import annotations

import hashlib
import inspect
import os
import types

from numba import njit
from numba.extending import is_jitted

__all__ = ["instantiate", "sources_stamp"]


_INSTANCES: dict = {}


def _code_digest(code) -> str:
    """A digest of a code object's content (nested code objects by content, not by address)."""
    h = hashlib.sha1(code.co_code)
    for c in code.co_consts:
        h.update((_code_digest(c) if isinstance(c, types.CodeType) else repr(c)).encode())
    h.update(repr((code.co_names, code.co_varnames, code.co_freevars)).encode())
    return h.hexdigest()[:16]


def _identity(value) -> str | None:
    """A string that changes whenever ``value`` (a bound name of a template) could compile differently,
    or None when that cannot be told (the instance is then compiled without a disk cache).

    A user's numba function counts only if it was compiled with ``cache=True``: it then has numba's own
    caching rules (its module globals are frozen when compiled; edits to functions it calls in other
    files are not detected), and no weaker ones. Its identity is its module, name, code, defaults,
    closure constants and its source file's size and time stamp.
    """
    if isinstance(value, bool | int | float | str) or value is None:
        return repr(value)
    if isinstance(value, tuple) and all(isinstance(v, bool | int | float) for v in value):
        return repr(value)
    if getattr(value, "_pptc_uncacheable", False):
        return None
    key = getattr(value, "_pptc_key", None)
    if key is not None:
        return key
    if not is_jitted(value) or type(getattr(value, "_cache", None)).__name__ == "NullCache":
        return None
    fn = value.py_func
    values = [c.cell_contents for c in fn.__closure__ or ()] + list(fn.__defaults__ or ())
    values += [v for _, v in sorted((fn.__kwdefaults__ or {}).items())]
    parts = [_identity(v) for v in values]
    if any(p is None for p in parts):
        return None
    try:
        path = inspect.getsourcefile(fn)
        st = os.stat(path)
    except (TypeError, OSError):
        return None
    code = fn.__code__  # the qualname alone is not unique (two lambdas in one function)
    return (f"{fn.__module__}.{fn.__qualname__}:{code.co_firstlineno}:{_code_digest(code)}"
            f"@{path}:{st.st_size}:{st.st_mtime_ns}({','.join(parts)})")


def _stamp(path: str) -> str:
    st = os.stat(path)
    return f"{os.path.basename(path)}:{st.st_size}:{st.st_mtime_ns}"


def _kernel_sources_stamp() -> str:
    """Size and time stamp of the pptc files whose kernels the templates inline (numba checks only this file)."""
    here = os.path.dirname(os.path.abspath(__file__))
    return ",".join(_stamp(os.path.join(here, name)) for name in ("_law.py", "_dsc_law.py", "functions.py"))


_KERNEL_SOURCES = _kernel_sources_stamp()


def _uses_numba(path: str) -> bool:
    """Whether a source file mentions numba: only such a file can hold code a compiled function inlines."""
    with open(path, "rb") as f:
        return b"numba" in f.read()


def sources_stamp(*modules) -> str:
    """Size and time stamp of every ``.py`` file of these packages or modules that uses numba (for
    :func:`instantiate`; a file without compiled code, a table's layout say, cannot change compiled code)."""
    parts = []
    for mod in modules:
        path = getattr(mod, "__file__", None) or str(mod)
        if os.path.basename(path) == "__init__.py":
            folder = os.path.dirname(path)
            paths = [os.path.join(folder, f) for f in sorted(os.listdir(folder)) if f.endswith(".py")]
        else:
            paths = [path]
        parts += [_stamp(p) for p in paths if _uses_numba(p)]
    return ",".join(parts)


def instantiate(template, inline: bool = False, sources: str = "", **bound):
    """``template`` compiled with its free names bound to ``bound``, disk-cached under a hashed name.

    The name hashes what was bound, the time stamps of pptc's kernel files and ``sources`` (a
    :func:`sources_stamp` of the files whose kernels the template inlines), so that editing the law, a
    time function, a bound user function or one of those files makes a new instance instead of loading
    a stale one (numba's own cache checks only the file of the function it caches).
    """
    idents = {name: _identity(v) for name, v in bound.items()}
    cacheable = all(v is not None for v in idents.values())
    if cacheable:
        digest = hashlib.sha1(repr((_KERNEL_SOURCES, sources, sorted(idents.items()))).encode()).hexdigest()[:16]
        memo_key = (template.__qualname__, digest)
    else:  # the bound objects stay alive in the instance's globals, so their ids are not reused
        memo_key = (template.__qualname__, sources, tuple((k, id(v)) for k, v in sorted(bound.items())))
        digest = f"nocache{len(_INSTANCES)}"
    inst = _INSTANCES.get(memo_key)
    if inst is None:
        glob = dict(template.__globals__)
        glob.update(bound)
        fn = types.FunctionType(template.__code__, glob, template.__name__, template.__defaults__)
        fn.__qualname__ = f"{template.__qualname__}_{digest}"
        fn.__module__ = template.__module__
        inst = njit(cache=cacheable, inline="always" if inline else "never", error_model="numpy")(fn)
        if cacheable:
            inst._pptc_key = f"{template.__module__}.{fn.__qualname__}"
        else:
            inst._pptc_uncacheable = True
        _INSTANCES[memo_key] = inst
    return inst
