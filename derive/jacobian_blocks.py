"""CVODES's jacF as column blocks, each compiled in a translation unit of its own.

A closed loop's jacF is the one unit that the others wait for: nps-auv2 Remark 5's
compiles in 2.3 s of the library's 2.7 s on two cores, while the right-hand side and the
outputs take 0.4 and 1.1 s. gcc compiles one unit on one core, so the Jacobian is split by
columns, J = [J_0 J_1], each block an SX function of the DAE's inputs (t, x, z, p, u) in its
own unit, and ``jacF`` is a small C function that calls them.

In compressed column storage the nonzeros of a column block are a contiguous run of the
whole matrix's nonzeros, in the same order: block k writes its nonzeros straight into
jac_ode_x at the offset of its first column, and ``jacF`` needs no copy. Its sparsity is
the blocks' side by side, so the two agree by construction.

The wrapper follows the calling convention of CasADi's generated C (the functions
``casadi.external`` looks up: ``jacF``, ``jacF_n_in``, ``jacF_n_out``,
``jacF_sparsity_in``, ``jacF_sparsity_out``, ``jacF_name_in``, ``jacF_name_out``,
``jacF_work`` and the memory hooks); it is text generated here, like the rest of the file,
and appended to the first block's unit, which defines ``casadi_real``, ``casadi_int`` and
``CASADI_SYMBOL_EXPORT``.
"""

from __future__ import annotations

import casadi as ca

__all__ = ["BLOCKS", "jacobian_blocks", "wrapper_source"]

#: Column blocks of a jacF without an allocation: one per core of the project's 2-core machine.
BLOCKS = 2
_INPUTS = ("t", "x", "z", "p", "u")
_OUTPUTS = ("jac_ode_x", "jac_alg_x", "jac_ode_z", "jac_alg_z")


def jacobian_blocks(ode: ca.SX, inputs: list, blocks: int = BLOCKS) -> list[ca.Function]:
    """d ode/dx by column blocks: ``jacF_block{k}(t, x, z, p, u) -> J[:, columns of block k]``.

    Parameters
    ----------
    ode : casadi.SX (nx, 1)
    inputs : list of casadi.SX
        t, x, z, p, u of the DAE.
    blocks : int
        Number of blocks; the columns are split so that the blocks have about as many
        structural nonzeros each.

    Returns
    -------
    list of casadi.Function
    """
    x = inputs[1]
    J = ca.jacobian(ode, x)
    colind = J.sparsity().colind()
    nnz, nx = J.nnz(), x.numel()
    edges = [0]
    for k in range(1, blocks):
        target = k * nnz / blocks
        edges.append(max(edges[-1], min(range(nx + 1), key=lambda c: abs(colind[c] - target))))
    edges.append(nx)
    return [ca.Function(f"jacF_block{k}", inputs, [J[:, edges[k]:edges[k + 1]]], list(_INPUTS), ["jac"])
            for k in range(blocks)]


def _array(name: str, values: list[int]) -> str:
    return f"static const casadi_int {name}[{len(values)}] = {{{', '.join(str(v) for v in values)}}};\n"


def _switch(prefix: str, kind: str, cases: list[str]) -> str:
    body = "".join(f"    case {k}: return {c};\n" for k, c in enumerate(cases))
    return (f"CASADI_SYMBOL_EXPORT {kind} jacF_{prefix}(casadi_int i) {{\n  switch (i) {{\n{body}"
            "    default: return 0;\n  }\n}\n\n")


def wrapper_source(blocks: list[ca.Function]) -> str:
    """C source of ``jacF`` calling the blocks, with CasADi's metadata functions.

    Parameters
    ----------
    blocks : list of casadi.Function
        From :func:`jacobian_blocks`, in column order.

    Returns
    -------
    str
    """
    nx = blocks[0].size1_out(0)
    whole = ca.horzcat(*[ca.DM(b.sparsity_out(0), 1) for b in blocks]).sparsity()
    inputs = [blocks[0].sparsity_in(i) for i in range(5)]
    outputs = [whole, ca.Sparsity(0, nx), ca.Sparsity(nx, 0), ca.Sparsity(0, 0)]
    arrays = "".join(_array(f"jacF_sp_in{i}", list(s.compress())) for i, s in enumerate(inputs))
    arrays += "".join(_array(f"jacF_sp_out{i}", list(s.compress())) for i, s in enumerate(outputs))
    sz_arg = max([5, *(b.sz_arg() for b in blocks)])
    sz_res = max([4, *(b.sz_res() for b in blocks)])
    sz_iw, sz_w = max(b.sz_iw() for b in blocks), max(b.sz_w() for b in blocks)
    block_res = max(b.sz_res() for b in blocks)
    offsets, calls, decls = 0, [], []
    for k, b in enumerate(blocks):
        decls.append(f"int jacF_block{k}(const casadi_real** arg, casadi_real** res, casadi_int* iw, "
                     "casadi_real* w, int mem);\n")
        calls.append(f"  r[0] = res[0] + {offsets};\n  if (jacF_block{k}(arg, r, iw, w, 0)) return 1;\n")
        offsets += b.nnz_out(0)
    return ("\n/* jacF: d ode/dx of the closed loop, from its column blocks (derive/jacobian_blocks.py) */\n"
            + "".join(decls) + arrays
            + "\nCASADI_SYMBOL_EXPORT int jacF(const casadi_real** arg, casadi_real** res, casadi_int* iw, "
              "casadi_real* w, int mem) {\n"
              f"  casadi_real* r[{block_res}];\n  casadi_int k;\n  if (res[0] == 0) return 0;\n"
              f"  for (k = 1; k < {block_res}; ++k) r[k] = 0;\n" + "".join(calls) + "  return 0;\n}\n\n"
            + "CASADI_SYMBOL_EXPORT int jacF_checkout(void) { return 0; }\n\n"
              "CASADI_SYMBOL_EXPORT void jacF_release(int mem) { }\n\n"
              "CASADI_SYMBOL_EXPORT void jacF_incref(void) { }\n\n"
              "CASADI_SYMBOL_EXPORT void jacF_decref(void) { }\n\n"
              "CASADI_SYMBOL_EXPORT casadi_int jacF_n_in(void) { return 5; }\n\n"
              "CASADI_SYMBOL_EXPORT casadi_int jacF_n_out(void) { return 4; }\n\n"
              "CASADI_SYMBOL_EXPORT casadi_real jacF_default_in(casadi_int i) { return 0; }\n\n"
            + _switch("name_in", "const char*", [f'"{n}"' for n in _INPUTS])
            + _switch("name_out", "const char*", [f'"{n}"' for n in _OUTPUTS])
            + _switch("sparsity_in", "const casadi_int*", [f"jacF_sp_in{i}" for i in range(5)])
            + _switch("sparsity_out", "const casadi_int*", [f"jacF_sp_out{i}" for i in range(4)])
            + "CASADI_SYMBOL_EXPORT int jacF_work(casadi_int *sz_arg, casadi_int* sz_res, casadi_int *sz_iw, "
              "casadi_int *sz_w) {\n"
              f"  if (sz_arg) *sz_arg = {sz_arg};\n  if (sz_res) *sz_res = {sz_res};\n"
              f"  if (sz_iw) *sz_iw = {sz_iw};\n  if (sz_w) *sz_w = {sz_w};\n  return 0;\n}}\n\n"
            + "CASADI_SYMBOL_EXPORT int jacF_work_bytes(casadi_int *sz_arg, casadi_int* sz_res, casadi_int *sz_iw, "
              "casadi_int *sz_w) {\n"
              f"  if (sz_arg) *sz_arg = {sz_arg}*sizeof(const casadi_real*);\n"
              f"  if (sz_res) *sz_res = {sz_res}*sizeof(casadi_real*);\n"
              f"  if (sz_iw) *sz_iw = {sz_iw}*sizeof(casadi_int);\n  if (sz_w) *sz_w = {sz_w}*sizeof(casadi_real);\n"
              "  return 0;\n}\n")
