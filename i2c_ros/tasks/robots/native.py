"""The robot's model as machine code for the compiled E-step (method sections 3 and 7).

The CasADi expressions of :mod:`.symbolic` (the step, the features and their exact
Jacobians) are written out as C (``casadi.CodeGenerator``) with a batch loop around
them, compiled by the system's C compiler into a shared library cached under
``$XDG_CACHE_HOME/i2c_ros/urdf`` (default ``~/.cache/i2c_ros/urdf``) by the hash of its
source, and called from the numba functions of the :mod:`i2c_ros.tasks.model` contract
through ``ctypes`` (numba calls a ctypes function directly, without the interpreter).

The batch loop does two things per point:

- a point equal to the previous one reuses its value (the cubature points along the input
  directions share the state, so the features are evaluated half as often);
- with ``tangent`` (the default), in a batch of odd size whose last point is the centre
  (the linearisation stencil of method section 3, ``m +- h e_i`` then ``m``), a point that
  differs from the centre in one coordinate ``j`` by at most ``1e-5 max(1, |m_j|)`` is
  given the tangent value ``y(m) + J(m)[:, j] (z_j - m_j)`` with the exact Jacobian
  ``J(m)`` (CasADi's algorithmic derivative of the ABA step, equal to Pinocchio's
  analytical ``computeABADerivatives``). The solver's central difference of the stencil
  then returns ``J(m)`` to rounding: the linearisation uses analytical derivatives, at
  the cost of one Jacobian per stencil instead of ``2n`` evaluations. Other point sets
  (cubature, unscented) are evaluated point by point; a tangent value differs from the
  true one by ``O(1e-10)`` relative.

With ``tangent`` the model also gives the contract's ``dynamics_jacobian`` and
``features_jacobian`` (the same exact Jacobians at one point), so that the E-step's
linearisation takes them directly and builds no stencil for the running cells.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import casadi as ca
import numba

from i2c_ros.tasks.model import DYNAMICS_TYPE, FEATURES_TYPE, JACOBIAN_TYPE
from i2c_ros.tasks.robots.symbolic import Expressions
from i2c_ros.tasks.validation import TaskError

CFLAGS = ('-O3', '-shared', '-fPIC')
HOST_FLAGS = {'avx2': '-mavx2', 'fma': '-mfma'}
TANGENT_TOL = 1e-5

_WRAPPER = r'''
#include <math.h>
#include <string.h>
#define NX {nx}
#define NU {nu}
#define NPHI {nphi}
#define NZ (NX + NU)
#define TOL {tol}

static void step_eval(const double* z, const double* p, double* f) {{
  const casadi_real* arg[{step_arg}]; casadi_real* res[{step_res}];
  casadi_int iw[{step_iw} + 1]; casadi_real w[{step_w} + 1];
  arg[0] = z; arg[1] = z + NX; arg[2] = p; res[0] = f;
  i2c_step(arg, res, iw, w, 0);
}}
static void step_jac_eval(const double* z, const double* p, double* f, double* J) {{
  const casadi_real* arg[{jac_arg}]; casadi_real* res[{jac_res}];
  casadi_int iw[{jac_iw} + 1]; casadi_real w[{jac_w} + 1];
  arg[0] = z; arg[1] = z + NX; arg[2] = p; res[0] = f; res[1] = J;
  i2c_step_jac(arg, res, iw, w, 0);
}}
static void phi_eval(const double* x, const double* p, double* f) {{
  const casadi_real* arg[{phi_arg}]; casadi_real* res[{phi_res}];
  casadi_int iw[{phi_iw} + 1]; casadi_real w[{phi_w} + 1];
  arg[0] = x; arg[1] = p; res[0] = f;
  i2c_phi(arg, res, iw, w, 0);
}}
static void phi_jac_eval(const double* x, const double* p, double* f, double* J) {{
  const casadi_real* arg[{phijac_arg}]; casadi_real* res[{phijac_res}];
  casadi_int iw[{phijac_iw} + 1]; casadi_real w[{phijac_w} + 1];
  arg[0] = x; arg[1] = p; res[0] = f; res[1] = J;
  i2c_phi_jac(arg, res, iw, w, 0);
}}
/* -1: z equals c; j: z differs from c only in coordinate j, and by little; -2: otherwise */
static int tangent_coordinate(const double* z, const double* c, int n) {{
  int j = -1;
  for (int i = 0; i < n; ++i) {{
    if (z[i] != c[i]) {{
      double s = fabs(c[i]) > 1.0 ? fabs(c[i]) : 1.0;
      if (j != -1 || fabs(z[i] - c[i]) > TOL * s) return -2;
      j = i;
    }}
  }}
  return j;
}}

void i2c_dynamics(const double* p, const double* x, long long xs0, long long xs1,
                  const double* u, long long us0, long long us1, double* out, long long os0,
                  long long os1, long long B, int tangent) {{
  double z[NZ], c[NZ], prev[NZ], y[NX], fc[NX], J[NX * NZ];
  int centre = tangent && B >= 3 && (B & 1), jac = 0, have_prev = 0;
  if (centre) {{
    for (int i = 0; i < NX; ++i) c[i] = x[(B - 1) * xs0 + i * xs1];
    for (int i = 0; i < NU; ++i) c[NX + i] = u[(B - 1) * us0 + i * us1];
  }}
  for (long long b = 0; b < B; ++b) {{
    for (int i = 0; i < NX; ++i) z[i] = x[b * xs0 + i * xs1];
    for (int i = 0; i < NU; ++i) z[NX + i] = u[b * us0 + i * us1];
    int k = centre ? tangent_coordinate(z, c, NZ) : -2;
    if (k >= -1) {{
      if (!jac) {{ step_jac_eval(c, p, fc, J); jac = 1; }}
      double d = k >= 0 ? z[k] - c[k] : 0.0;
      for (int i = 0; i < NX; ++i)
        out[b * os0 + i * os1] = fc[i] + (k >= 0 ? J[k * NX + i] * d : 0.0);
      continue;
    }}
    if (!have_prev || memcmp(z, prev, sizeof z) != 0) {{
      step_eval(z, p, y);
      memcpy(prev, z, sizeof z);
      have_prev = 1;
    }}
    for (int i = 0; i < NX; ++i) out[b * os0 + i * os1] = y[i];
  }}
}}

void i2c_features(const double* p, const double* x, long long xs0, long long xs1,
                  double* out, long long os0, long long os1, long long B, int tangent) {{
  double z[NX], c[NX], prev[NX], y[NPHI], fc[NPHI], J[NPHI * NX];
  int centre = tangent && B >= 3 && (B & 1), jac = 0, have_prev = 0;
  if (centre) for (int i = 0; i < NX; ++i) c[i] = x[(B - 1) * xs0 + i * xs1];
  for (long long b = 0; b < B; ++b) {{
    for (int i = 0; i < NX; ++i) z[i] = x[b * xs0 + i * xs1];
    int k = centre ? tangent_coordinate(z, c, NX) : -2;
    if (k >= -1) {{
      if (!jac) {{ phi_jac_eval(c, p, fc, J); jac = 1; }}
      double d = k >= 0 ? z[k] - c[k] : 0.0;
      for (int i = 0; i < NPHI; ++i)
        out[b * os0 + i * os1] = fc[i] + (k >= 0 ? J[k * NPHI + i] * d : 0.0);
      continue;
    }}
    if (!have_prev || memcmp(z, prev, sizeof z) != 0) {{
      phi_eval(z, p, y);
      memcpy(prev, z, sizeof z);
      have_prev = 1;
    }}
    for (int i = 0; i < NPHI; ++i) out[b * os0 + i * os1] = y[i];
  }}
}}

/* g(z) and dg/dz at one z into y (NOUT) and J (NOUT, NIN), any strides */
#define AT_ONE_POINT(name, eval, NIN, NOUT) \
void name(const double* p, const double* z, long long zs, double* y, long long ys, \
          double* J, long long js0, long long js1) {{ \
  double c[NIN], fc[NOUT], Jc[NOUT * NIN]; \
  for (int i = 0; i < NIN; ++i) c[i] = z[i * zs]; \
  eval(c, p, fc, Jc); \
  for (int i = 0; i < NOUT; ++i) y[i * ys] = fc[i]; \
  for (int i = 0; i < NOUT; ++i) \
    for (int k = 0; k < NIN; ++k) J[i * js0 + k * js1] = Jc[k * NOUT + i]; \
}}
AT_ONE_POINT(i2c_dynamics_jacobian, step_jac_eval, NZ, NX)
AT_ONE_POINT(i2c_features_jacobian, phi_jac_eval, NX, NPHI)
'''


def cache_dir() -> Path:
    """``$XDG_CACHE_HOME/i2c_ros/urdf`` (default ``~/.cache/i2c_ros/urdf``), else in tmp."""
    base = os.environ.get('XDG_CACHE_HOME') or os.path.join(os.path.expanduser('~'), '.cache')
    path = Path(base) / 'i2c_ros' / 'urdf'
    try:
        path.mkdir(parents=True, exist_ok=True)
        return path
    except OSError:
        uid = os.getuid() if hasattr(os, 'getuid') else 0
        path = Path(tempfile.gettempdir()) / f'i2c_ros-urdf-{uid}'
        path.mkdir(parents=True, exist_ok=True)
        return path


def compiler() -> str | None:
    """The C compiler: ``$CC``, else ``cc`` or ``gcc`` on the path; ``None`` if none."""
    for name in (os.environ.get('CC', ''), 'cc', 'gcc'):
        if name and shutil.which(name):
            return name
    return None


def _sizes(name: str, f: ca.Function) -> dict[str, int]:
    return {f'{name}_arg': int(f.sz_arg()), f'{name}_res': int(f.sz_res()),
            f'{name}_iw': int(f.sz_iw()), f'{name}_w': int(f.sz_w())}


def c_source(e: Expressions) -> str:
    """The C source of the step, the features, their Jacobians and the batch loops."""
    z = ca.vertcat(e.x, e.u)
    functions = {
        'step': ca.Function('i2c_step', [e.x, e.u, e.p], [e.step]),
        'jac': ca.Function('i2c_step_jac', [e.x, e.u, e.p],
                           [e.step, ca.densify(ca.jacobian(e.step, z))]),
        'phi': ca.Function('i2c_phi', [e.x, e.p], [e.features]),
        'phijac': ca.Function('i2c_phi_jac', [e.x, e.p],
                              [e.features, ca.densify(ca.jacobian(e.features, e.x))]),
    }
    gen = ca.CodeGenerator('i2c_model.c', {'with_header': False, 'casadi_int': 'long long'})
    sizes: dict[str, int] = {}
    for name, f in functions.items():
        gen.add(f)
        sizes.update(_sizes(name, f))
    return str(gen.dump()) + _WRAPPER.format(
        nx=e.x.numel(), nu=e.u.numel(), nphi=e.features.numel(), tol=TANGENT_TOL, **sizes)


def host_flags() -> tuple[str, ...]:
    """``-mavx2 -mfma`` when this CPU has both, else none (also when LLVM cannot tell).

    The generated scalar code then uses the three-operand encodings and fused
    multiply-adds (docs/results/robots.md has the measured gain).
    The flags are part of the library's hash, so that a cache shared with a CPU without
    them never serves it there. With fused multiply-adds the results depend on the CPU at
    the level of rounding (about 1e-12 relative).
    """
    import llvmlite.binding as llvm  # type: ignore[import-untyped]

    try:
        features = llvm.get_host_cpu_features()
    except RuntimeError:
        return ()
    if all(features.get(name, False) for name in HOST_FLAGS):
        return tuple(HOST_FLAGS.values())
    return ()


def build_library(source: str) -> Path:
    """The shared library of ``source``, compiled once and cached by its hash and flags."""
    cc = compiler()
    if cc is None:
        raise TaskError('the compiled URDF model needs a C compiler (cc, gcc or $CC); '
                        "install one, or pass compiled=False for Pinocchio's Python path")
    flags = (*CFLAGS, *host_flags())
    digest = hashlib.sha256((source + ' '.join(flags)).encode()).hexdigest()[:20]
    directory = cache_dir()
    library = directory / f'i2c_urdf_{digest}.so'
    if library.is_file():
        return library
    with tempfile.TemporaryDirectory(dir=directory) as tmp:
        c_file = Path(tmp) / 'model.c'
        c_file.write_text(source, encoding='utf-8')
        target = Path(tmp) / 'model.so'
        run = subprocess.run([cc, *flags, '-o', str(target), str(c_file), '-lm'],
                             capture_output=True, text=True, check=False)
        if run.returncode != 0:
            first = (run.stderr.strip().splitlines() or ['no output'])[0]
            raise TaskError(f'compiling the URDF model failed ({cc}): {first}')
        os.replace(target, library)
    return library


_LL = ctypes.c_longlong
_VP = ctypes.c_void_p


def _options() -> dict[str, Any]:
    from i2c_ros.numerics.jit import _nrt_option_available

    options: dict[str, Any] = {'nogil': True, 'error_model': 'numpy'}
    if _nrt_option_available():
        options['_nrt'] = False
    return options


def _at_one_point(c_function: Any) -> Callable[..., None]:
    """The contract's ``jacobian(p, z, y, J)`` around a C function of ``_WRAPPER``."""
    c_function.argtypes = [_VP, _VP, _LL, _VP, _LL, _VP, _LL, _LL]
    c_function.restype = None

    def jacobian(p: Any, z: Any, y: Any, J: Any) -> None:
        c_function(p.ctypes.data, z.ctypes.data, z.strides[0] // 8, y.ctypes.data,
                   y.strides[0] // 8, J.ctypes.data, J.strides[0] // 8, J.strides[1] // 8)

    return jacobian


def contract_functions(library: Path, tangent: bool = True
                       ) -> tuple[Callable[..., None], Callable[..., None], Callable[..., None],
                                  Callable[..., None], Any]:
    """``(dynamics, features, dynamics_jacobian, features_jacobian, handle)`` of the contract.

    Numba functions, compiled here for the E-step's signatures, and on demand for other
    array types (not cached on disk: the addresses of the library's functions are frozen
    into the machine code); ``handle`` keeps the library loaded.
    """
    handle = ctypes.CDLL(str(library))
    c_dyn = handle.i2c_dynamics
    c_dyn.argtypes = [_VP, _VP, _LL, _LL, _VP, _LL, _LL, _VP, _LL, _LL, _LL, ctypes.c_int]
    c_dyn.restype = None
    c_phi = handle.i2c_features
    c_phi.argtypes = [_VP, _VP, _LL, _LL, _VP, _LL, _LL, _LL, ctypes.c_int]
    c_phi.restype = None
    flag = 1 if tangent else 0
    c_djac = handle.i2c_dynamics_jacobian
    c_fjac = handle.i2c_features_jacobian

    def dynamics(p: Any, x: Any, u: Any, out: Any) -> None:
        c_dyn(p.ctypes.data, x.ctypes.data, x.strides[0] // 8, x.strides[1] // 8,
              u.ctypes.data, u.strides[0] // 8, u.strides[1] // 8, out.ctypes.data,
              out.strides[0] // 8, out.strides[1] // 8, x.shape[0], flag)

    def features(p: Any, x: Any, out: Any) -> None:
        c_phi(p.ctypes.data, x.ctypes.data, x.strides[0] // 8, x.strides[1] // 8,
              out.ctypes.data, out.strides[0] // 8, out.strides[1] // 8, x.shape[0], flag)

    options = _options()
    compiled = []
    for function, kind in ((dynamics, DYNAMICS_TYPE), (features, FEATURES_TYPE),
                           (_at_one_point(c_djac), JACOBIAN_TYPE),
                           (_at_one_point(c_fjac), JACOBIAN_TYPE)):
        dispatcher = numba.njit(**options)(function)
        dispatcher.compile(kind.signature)
        compiled.append(dispatcher)
    return compiled[0], compiled[1], compiled[2], compiled[3], handle
