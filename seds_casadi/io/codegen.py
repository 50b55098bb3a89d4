"""Generated C for a model: CasADi's standard API plus plain, thread-safe wrappers.

``NAME.c`` and ``NAME.h`` hold CasADi's generated functions ``NAME`` (``x -> xdot``) and
``NAME_jac`` (``x -> J``) with their usual companions (``NAME_work``, ``NAME_sparsity_in``,
...), and two wrappers::

    int NAME_velocity(const double *x, double *xdot);   /* x[d] -> xdot[d] */
    int NAME_jacobian(const double *x, double *jac);    /* x[d] -> J[d*d], column-major */

The wrappers keep CasADi's work arrays on the stack, sized by ``NAME_work`` at generation
time (the header's ``NAME_SZ_*``): no allocation, no global state, safe to call from
several threads.  docs/deploy.md shows how to compile and call them.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path

import casadi as ca

from ..core.fileio import write_text_atomic
from ..core.types import PathLike
from ..model.gmm import GMM
from .functions import check_name, jacobian_function, velocity_function

_EXTERN_C_END = '#ifdef __cplusplus\n} /* extern "C" */\n#endif'
WORK_FIELDS = ("ARG", "RES", "IW", "W")


def work_sizes(header: str, function: str) -> dict[str, int]:
    """``{"ARG", "RES", "IW", "W"} -> size`` from a generated header's ``function_SZ_*``."""
    sizes = {}
    for field in WORK_FIELDS:
        match = re.search(rf"^#define {re.escape(function)}_SZ_{field} (\d+)$", header, re.M)
        if match is None:
            raise RuntimeError(f"generated header: expected '#define {function}_SZ_{field} N', "
                               f"got none (CasADi {ca.__version__})")
        sizes[field] = int(match.group(1))
    return sizes


def _wrapper(wrapper: str, function: str, sizes: dict, out_name: str, doc: str) -> str:
    n = {k: max(v, 1) for k, v in sizes.items()}  # ISO C has no zero-length arrays
    return f"""
/* {doc} Returns {function}'s status (0 on success). */
CASADI_SYMBOL_EXPORT int {wrapper}(const double *x, double *{out_name}) {{
  const casadi_real *arg[{n["ARG"]}] = {{0}};
  casadi_real *res[{n["RES"]}] = {{0}};
  casadi_int iw[{n["IW"]}];
  casadi_real w[{n["W"]}];
  arg[0] = x;
  res[0] = {out_name};
  return {function}(arg, res, iw, w, 0);
}}
"""


def _numbers(values) -> str:
    return ", ".join(repr(float(v)) for v in values)


def _header_notes(model: GMM, name: str) -> str:
    d = model.n_dims
    lines = [f"/* seds-casadi model '{name}': K = {model.n_components}, d = {d}.",
             f"   attractor xi* = [{_numbers(model.attractor)}]"]
    if not model.metric_is_identity:
        rows = "; ".join(_numbers(row) for row in model.metric)
        lines.append(f"   Lyapunov metric P = [{rows}], V = (x - xi*)^T P (x - xi*)")
    lines.append("   Plain wrappers: no allocation, no global state, thread safe. */")
    return "\n".join(lines) + f"""
#define {name}_N_DIMS {d}
#define {name}_N_COMPONENTS {model.n_components}
int {name}_velocity(const double *x, double *xdot);
int {name}_jacobian(const double *x, double *jac);
"""


def generate_c(model: GMM, folder: PathLike, name: str = "seds") -> dict[str, Path]:
    """Write ``NAME.c`` and ``NAME.h`` for ``model`` into ``folder``.

    Parameters
    ----------
    model : GMM
    folder : path
        Created if missing; files are written atomically once both are generated.
    name : str
        A C identifier: the prefix of every generated symbol.

    Returns
    -------
    dict
        ``{"c": path, "h": path}``.
    """
    name = check_name(name)
    velocity = velocity_function(model, name)
    jacobian = jacobian_function(model, f"{name}_jac")
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{name}.c", {"with_header": True})
        cg.add(velocity)
        cg.add(jacobian)
        cg.generate(tmp + "/")
        source = (Path(tmp) / f"{name}.c").read_text()
        header = (Path(tmp) / f"{name}.h").read_text()
    wrappers = (_wrapper(f"{name}_velocity", name, work_sizes(header, name), "xdot",
                         f"xdot[{model.n_dims}] = f(x[{model.n_dims}]).")
                + _wrapper(f"{name}_jacobian", f"{name}_jac", work_sizes(header, f"{name}_jac"),
                           "jac", "jac[i + d j] = d xdot_i / d x_j (column-major)."))
    if source.count(_EXTERN_C_END) != 1 or header.count(_EXTERN_C_END) != 1:
        raise RuntimeError(f"generated C: expected one closing extern \"C\" block in {name}.c and "
                           f"{name}.h, got a layout CasADi {ca.__version__} did not write before")
    source = source.replace(_EXTERN_C_END, wrappers + "\n" + _EXTERN_C_END)
    guard = f"{name.upper()}_SEDS_CASADI_H"
    header = (f"#ifndef {guard}\n#define {guard}\n"
              + header.replace(_EXTERN_C_END, _header_notes(model, name) + _EXTERN_C_END)
              + f"#endif /* {guard} */\n")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    return {"c": write_text_atomic(folder / f"{name}.c", source),
            "h": write_text_atomic(folder / f"{name}.h", header)}


# --------------------------------------------------------------------- compiling
def c_compiler() -> str | None:
    """The system C compiler (``cc``, ``gcc`` or ``clang`` on PATH) if one builds a test
    program, else ``None``."""
    for candidate in ("cc", "gcc", "clang"):
        path = shutil.which(candidate)
        if path is None:
            continue
        with tempfile.TemporaryDirectory() as tmp:
            src = Path(tmp) / "probe.c"
            src.write_text("#include <math.h>\nint main(void) { return (int) exp(0.0) - 1; }\n")
            proc = subprocess.run([path, str(src), "-o", str(Path(tmp) / "probe"), "-lm"],
                                  capture_output=True, timeout=60)
            if proc.returncode == 0:
                return path
    return None


def compile_c(sources: Sequence[PathLike], output: PathLike, flags: Sequence[str] = ("-O2",),
              compiler: str | None = None) -> Path:
    """Compile C ``sources`` into ``output`` (add ``-shared -fPIC`` for a library).

    Parameters
    ----------
    sources : list of path
    output : path
    flags : tuple of str
        Compiler flags.
    compiler : str, optional
        Default: :func:`c_compiler`.

    Raises
    ------
    RuntimeError
        If no compiler works or compiling fails (the compiler's message is included).
    """
    compiler = compiler or c_compiler()
    if compiler is None:
        raise RuntimeError("no working C compiler (cc, gcc or clang) on PATH")
    cmd = [compiler, *flags, *map(str, sources), "-o", str(output), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    if proc.returncode != 0:
        raise RuntimeError(f"compiling {' '.join(cmd)} failed: {proc.stderr.strip()[:2000]}")
    return Path(output)
