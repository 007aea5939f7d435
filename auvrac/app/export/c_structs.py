"""The exported package's data types, from the law's parameter layout: named fields with units.

The generated law reads one flat parameter vector p (its layout in the
manifest). A vehicle's engineer should not have to know that K starts at
offset 48: :func:`gains_struct` turns every block of the layout into a named
field of ``PREFIX_gains`` (the nominal model one field per parameter, a
symmetric matrix as a full ``[r][r]`` array of which the upper triangle is
read, a scalar gain by its name), and :func:`pack_source` writes the C that
packs the struct into p. The same description is recorded in the manifest
(:func:`struct_specs`), from which :class:`auvrac.runtime.controller.Controller`
builds its ctypes mirror, so the two cannot disagree.

Every struct is in ``PREFIX_real``: double by default, float when the package
is built with ``-DPREFIX_FLOAT``.
"""

from __future__ import annotations

import keyword
import re
from dataclasses import dataclass

from auvrac.core.layout import Block, Layout

__all__ = ["Field", "gains_struct", "pack_source", "struct_specs", "c_identifier", "C_KEYWORDS", "package_structs",
           "declarations", "unique_names"]

#: C99's keywords (a field or a prefix may not be one).
C_KEYWORDS = frozenset("""auto break case char const continue default do double else enum extern float for goto if
inline int long register restrict return short signed sizeof static struct switch typedef union unsigned void
volatile while _Bool _Complex _Imaginary""".split())


def c_identifier(text: str) -> str:
    """A C identifier for a parameter or block name: ``X_u|u|`` -> ``X_u_absu``, ``gain.rho`` -> ``rho``.

    Parameters
    ----------
    text : str
    """
    text = re.sub(r"\|(\w+)\|", r"abs\1", text)            # SNAME's |u| (derive's monomials)
    text = text.removeprefix("gain.")
    out = re.sub(r"\W", "_", text).strip("_") or "x"
    out = f"_{out}" if out[0].isdigit() else out
    return f"{out}_" if out in C_KEYWORDS or keyword.iskeyword(out) else out


@dataclass(frozen=True)
class Field:
    """One field of a generated struct.

    Attributes
    ----------
    name : str
        C identifier.
    ctype : str
        ``"real"``, ``"int"`` or the name of another struct of the package.
    dims : tuple of int
        Array dimensions (empty for a scalar).
    unit : str
    doc : str
    """

    name: str
    ctype: str
    dims: tuple[int, ...]
    unit: str
    doc: str


def unique_names(names: list[str]) -> list[str]:
    """``names`` with a repeated one numbered (``X_u``, ``X_u_1``): field names must differ.

    Parameters
    ----------
    names : list[str]
    """
    seen: dict[str, int] = {}
    out = []
    for n in names:
        k = seen.get(n, 0)
        seen[n] = k + 1
        out.append(n if k == 0 else f"{n}_{k}")
    return out


def _model_fields(block: Block, units: dict) -> list[Field]:
    names = unique_names([c_identifier(e) for e in block.elements])
    return [Field(n, "real", (), units.get(e, ""), f"nominal {e}") for n, e in zip(names, block.elements, strict=True)]


def gains_struct(layout: Layout, model_units: dict) -> tuple[list[Field], list[Field]]:
    """The fields of ``PREFIX_model`` and of ``PREFIX_gains``, one per block of the law's p.

    Parameters
    ----------
    layout : Layout
        The exported law's p.
    model_units : dict of str to str
        Unit of each nominal model parameter.

    Returns
    -------
    model : list of Field
    gains : list of Field
    """
    model, gains = [], []
    for block in layout.blocks:
        if block.name == "model":
            model = _model_fields(block, model_units)
            gains.append(Field("model", "model", (), "SI", block.description))
            continue
        dims = tuple(block.shape) if block.shape else ()
        doc = block.description + (" (the upper triangle is read, i <= j)" if block.packing == "symmetric" else "")
        gains.append(Field(c_identifier(block.name), "real", dims, block.unit, doc))
    return model, gains


def pack_source(layout: Layout, p: str) -> str:
    """C of ``PREFIX_gains_to_vector(const PREFIX_gains* g, PREFIX_real* v)``: the struct into the flat vector.

    Parameters
    ----------
    layout : Layout
    p : str
        C prefix.
    """
    lines = [f"void {p}_gains_to_vector(const {p}_gains* g, {p}_real* v) {{", "    int i, j, k;",
             "    (void)i; (void)j;"]
    for block in layout.blocks:
        o = block.offset
        if block.name == "model":
            names = unique_names([c_identifier(e) for e in block.elements])
            lines += [f"    v[{o + k}] = g->model.{n};" for k, n in enumerate(names)]
            continue
        f = c_identifier(block.name)
        if not block.shape:
            lines.append(f"    v[{o}] = g->{f};")
        elif block.packing == "symmetric":
            n = block.shape[0]
            lines.append(f"    for (k = {o}, i = 0; i < {n}; ++i) for (j = i; j < {n}; ++j) v[k++] = g->{f}[i][j];")
        elif len(block.shape) == 1:
            lines.append(f"    for (i = 0; i < {block.shape[0]}; ++i) v[{o} + i] = g->{f}[i];")
        else:
            r, c = block.shape
            lines.append(f"    for (k = {o}, i = 0; i < {r}; ++i) for (j = 0; j < {c}; ++j) v[k++] = g->{f}[i][j];")
    lines.append("    (void)k;")
    lines.append("}")
    return "\n".join(lines) + "\n"


def struct_specs(structs: dict[str, list[Field]]) -> list:
    """The structs as JSON for the manifest: [[name, [[field, ctype, dims], ...]], ...], in declaration order
    (a list: the manifest's keys are sorted, and a struct must come after those it contains).

    Parameters
    ----------
    structs : dict of str to list of Field
    """
    return [[name, [[f.name, f.ctype, list(f.dims)] for f in fields]] for name, fields in structs.items()]


def _f(name, ctype, dims=(), unit="", doc=""):
    return Field(name, ctype, tuple(dims), unit, doc)


def package_structs(layout: Layout, model_units: dict, n_theta: int, n_act: int, ref_layout: Layout
                    ) -> dict[str, list[Field]]:
    """Every struct of the package, in declaration order (a struct after those it contains).

    Parameters
    ----------
    layout : Layout
        The law's p.
    model_units : dict of str to str
    n_theta : int
        Adapted parameters.
    n_act : int
        Actuators (6 virtual ones, one per axis, without an ``[actuators]`` block).
    ref_layout : Layout
        The reference filter's p_ref.
    """
    model, gains = gains_struct(layout, model_units)
    rate_units = "N/s, N m/s"
    out = {"model": model, "gains": gains} if model else {"gains": gains}
    out["limits"] = [
        _f("tau_max", "real", (6,), "N, N m", "|tau_i| <= tau_max[i] (INFINITY: no limit); applied before the "
           "allocation"),
        _f("tau_rate_max", "real", (6,), rate_units, "|tau_i(k) - tau_i(k-1)| <= tau_rate_max[i] dt "
           "(INFINITY: no limit)")]
    out["params"] = [
        _f("gains", "gains", (), "", "the law's gains and nominal model, by name"),
        _f("limits", "limits", (), "", "output saturation and slew-rate limits"),
        _f("theta_hat0", "real", (n_theta,), "SI of each parameter", "initial Theta_hat"),
        _f("alpha_hat0", "real", (), "N m", "initial alpha_hat (>= 0)"),
        _f("beta_hat0", "real", (), "N", "initial beta_hat (>= 0)"),
        _f("update", "int", (), "", "integration of the estimates: PREFIX_EULER or PREFIX_AB2 (Adams-Bashforth 2)"),
        _f("allocation", "real", (n_act * 6,), "-", "P, row by row (N_ACT x 6): thrust = clip(P tau), the weighted "
           "pseudo-inverse P = W B^T (B W B^T)^-1, W = diag(fmax^2)"),
        _f("forward", "real", (n_act,), "N (N m)", "largest forward force of each actuator"),
        _f("reverse", "real", (n_act,), "N (N m)", "largest reverse force of each actuator (magnitude)")]
    out["state"] = [
        _f("t", "real", (), "s", "since PREFIX_init (c(t) decays with it)"),
        _f("theta_hat", "real", (n_theta,), "SI of each parameter", "estimates of Theta_p"),
        _f("alpha_hat", "real", (), "N m", "estimate of alpha, >= 0"),
        _f("beta_hat", "real", (), "N", "estimate of beta, >= 0 (constant for Theorem 1)"),
        _f("theta_hat_dot", "real", (n_theta,), "SI/s", "the last step's rates (Adams-Bashforth 2)"),
        _f("alpha_hat_dot", "real", (), "N m/s", ""),
        _f("beta_hat_dot", "real", (), "N/s", ""),
        _f("tau", "real", (6,), "N, N m", "the last command (the slew-rate limit's reference)"),
        _f("steps", "int", (), "", "steps taken since PREFIX_init")]
    out["measurement"] = [
        _f("eta", "real", (6,), "m, m, m, rad, rad, rad", "NED position, zyx Euler angles"),
        _f("nu", "real", (6,), "m/s, m/s, m/s, rad/s, rad/s, rad/s", "body-fixed velocities"),
        _f("saturated", "real", (), "-", "1 while the actuators cannot produce the last command, else 0 (read by "
           "the anti-windup laws only; give 0 otherwise)")]
    out["reference"] = [
        _f("eta_des", "real", (6,), "m, rad", "desired position and attitude"),
        _f("eta_des_dot", "real", (6,), "m/s, rad/s", "its rate (earth frame)"),
        _f("eta_des_ddot", "real", (6,), "m/s^2, rad/s^2", "its acceleration")]
    out["output"] = [
        _f("tau", "real", (6,), "N, N m", "body-frame force and moment to command, within the limits"),
        _f("tau_eta", "real", (6,), "N, N m", "the law's force in the earth frame (paper eq. 6), before the limits"),
        _f("thrust", "real", (n_act,), "N (N m)", "actuator forces for tau, within their limits"),
        _f("saturated", "int", (), "", "1 if a limit acted (feed it back as measurement.saturated)")]
    out["reference_filter"] = [
        _f("x", "real", (18,), "m, rad and their first two rates", "state [x_f; x_f_dot; x_f_ddot]"),
        _f("setpoint", "real", (6,), "m, rad", "the set-point it heads for (the heading the short way round)"),
        _f("omega", "real", (6,), "rad/s", "bandwidth per axis"),
        _f("zeta", "real", (6,), "-", "damping ratio per axis")]
    if [b.name for b in ref_layout.blocks] != ["omega", "zeta"]:
        raise ValueError(f"the reference filter's parameters are {[b.name for b in ref_layout.blocks]}")
    return out


def _c_type(p: str, ctype: str) -> str:
    return {"real": f"{p}_real", "int": "int"}.get(ctype, f"{p}_{ctype}")


def declarations(p: str, structs: dict[str, list[Field]]) -> str:
    """The typedefs of ``structs``, every field with its unit and meaning.

    Parameters
    ----------
    p : str
        C prefix.
    structs : dict of str to list of Field
    """
    P = p.upper()
    out = []
    for name, fields in structs.items():
        out.append("typedef struct {")
        for f in fields:
            dims = "".join(f"[{d}]" for d in f.dims)
            note = "; ".join(x for x in (f.unit, f.doc.replace("PREFIX", P)) if x)
            out.append(f"    {_c_type(p, f.ctype)} {f.name}{dims};" + (f"  /* {note} */" if note else ""))
        out.append(f"}} {p}_{name};")
        out.append("")
    return "\n".join(out)
