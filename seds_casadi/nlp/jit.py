"""Compiled per-sample kernels: CasADi-generated C, built once, cached on disk by a hash.

The NLP maps small per-sample SX Functions over the data; CasADi's virtual machine evaluates
them several times slower than the same code compiled (``benchmarks/bench_jit.py``).
:func:`compiled` returns an external Function built from the generated C.  External
Functions carry no derivatives here, so only kernels that are evaluated and never
differentiated are compiled: the MSE's Hessian weights and gradient, the direction
objective's per-sample Hessian, up to :data:`MAX_INSTRUCTIONS` (the compiler's time outgrows
the gain beyond it).  The cache key is the SHA-256 of the C source, the compiler command and
the CasADi version, so a kernel is compiled once per model structure ``(K, d, objective, ...)``
and every data set, process and run after that loads it.  Without a working C compiler it
falls back to the interpreter with one warning.

Settings: ``SEDS_CASADI_JIT`` (``"1"``/``"0"``, default on), ``SEDS_CASADI_CACHE_DIR``
(default ``~/.cache/seds_casadi/jit``), ``CC`` (default ``cc``).
"""

from __future__ import annotations

import hashlib
import os
import shlex
import subprocess
import tempfile
import warnings
from pathlib import Path

import casadi as ca

CFLAGS = ("-O2", "-shared", "-fPIC")
MAX_INSTRUCTIONS = 60_000
"""Largest kernel compiled (CasADi instructions); bigger ones are interpreted.

The C compiler's time grows faster than the kernel: a per-sample Hessian in the packed terms of
K = 6 in 2-D (21k instructions) compiles in ~45 s on an idle core, while those of 3-D and 4-D
models with K = 8..10 (110k-440k) kept ``cc -O2`` busy for over 5 minutes each (stopped
there).  The MSE's natural-parameter kernels stay far below the cap (about 1k instructions
at K = 6 in 2-D); the direction objective's per-sample Hessian is the one it limits.
"""
_warned: set = set()
_loaded: dict = {}


def enabled() -> bool:
    """Whether kernels are compiled (``SEDS_CASADI_JIT`` not set to ``0``/``off``/``false``)."""
    return os.environ.get("SEDS_CASADI_JIT", "1").strip().lower() not in ("0", "off", "false", "no")


def cache_dir() -> Path:
    default = Path.home() / ".cache" / "seds_casadi" / "jit"
    return Path(os.environ.get("SEDS_CASADI_CACHE_DIR") or default)


def _compiler() -> list[str]:
    return shlex.split(os.environ.get("CC") or "cc")


def _source(fn: ca.Function) -> str:
    with tempfile.TemporaryDirectory(prefix="seds-jit-") as tmp:
        cg = ca.CodeGenerator(f"{fn.name()}.c", {"with_header": False})
        cg.add(fn)
        path = cg.generate(tmp + os.sep)
        return Path(path).read_text()


def library_path(fn: ca.Function) -> tuple[Path, str]:
    """Where the compiled ``fn`` lives in the cache, and its C source."""
    src = _source(fn)
    key = hashlib.sha256("\n".join([src, " ".join(_compiler() + list(CFLAGS)),
                                    ca.__version__]).encode()).hexdigest()[:24]
    return cache_dir() / f"{fn.name()}-{key}.so", src


def build(fn: ca.Function) -> Path:
    """Compile ``fn`` into the cache (if not there yet) and return the library's path.

    Raises
    ------
    RuntimeError
        The compiler is missing or failed.
    """
    lib, src = library_path(fn)
    if lib.exists():
        return lib
    lib.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="seds-jit-") as tmp:
        c_file = Path(tmp) / f"{fn.name()}.c"
        c_file.write_text(src)
        out = Path(tmp) / lib.name
        try:
            proc = subprocess.run([*_compiler(), *CFLAGS, str(c_file), "-o", str(out), "-lm"],
                                  capture_output=True, text=True, timeout=600)
        except (OSError, subprocess.TimeoutExpired) as exc:
            raise RuntimeError(f"cannot run the C compiler {_compiler()[0]!r}: {exc}") from None
        if proc.returncode != 0:
            raise RuntimeError(f"the C compiler failed: {proc.stderr.strip()[:300]}")
        staged = lib.with_suffix(f".{os.getpid()}.tmp")
        os.replace(out, staged)  # same folder as the target: the rename below is atomic
        os.replace(staged, lib)
    return lib


def compiled(fn: ca.Function) -> ca.Function:
    """``fn`` as a compiled external Function, or ``fn`` itself if JIT is off or unavailable,
    or ``fn`` is larger than :data:`MAX_INSTRUCTIONS`."""
    if not enabled() or fn.n_instructions() > MAX_INSTRUCTIONS:
        return fn
    try:
        lib = build(fn)
    except RuntimeError as exc:
        if "compiler" not in _warned:
            _warned.add("compiler")
            warnings.warn(f"compiled kernels unavailable ({exc}); using CasADi's interpreter, "
                          "which is slower but gives the same results", UserWarning, stacklevel=2)
        return fn
    key = str(lib)
    if key not in _loaded:
        _loaded[key] = ca.external(fn.name(), key)
    return _loaded[key]
