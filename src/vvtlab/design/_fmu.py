"""FMU export: controllers and identified models as FMI 2.0 co-simulation FMUs.

One source of truth: the FMU's C code *is* the C export (:func:`export_c`, or
:func:`export_lpv_c` for a gain schedule), byte for byte, plus a generated FMI 2.0
wrapper ``<id>_fmi2.c`` that keeps one instance's state struct and calls the
exported ``<id>_init`` / ``<id>_step``.  The archive holds

- ``modelDescription.xml`` (FMI 2.0, co-simulation, fixed communication step = the
  sample time, variables named after the model's labels, units, descriptions, a GUID
  derived from the content);
- ``sources/``: ``<id>.h``, ``<id>.c`` (the C export), ``<id>_fmi2.c`` and the FMI 2.0
  headers of the Modelica Association (2-Clause BSD; vendored in
  ``vvtlab/design/fmi2_headers``, each file says where it comes from), so the FMU can be
  built on any platform;
- ``binaries/<platform>/<id>.so`` compiled by the system C compiler (``cc``), unless a
  sources-only FMU is asked for.

Co-simulation semantics (one tick per communication step of ``dt`` s): at a
communication point ``t_k`` the master sets the inputs, reads the outputs
(``u_k = C x_k + D e_k``, clamped to the limits when there are limits) and calls
``fmi2DoStep(t_k, dt)``, which advances the discrete state once:
``x_{k+1} = A x_k + B e_k (+ L (u_k - v_k))``.  This is the order of
:class:`vvtlab.design.DiscreteController` and of ``vvtlab simulate``'s tick.  Only
FMI 2.0 is written (not FMI 3.0).
"""

from __future__ import annotations

import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal
from xml.sax.saxutils import quoteattr

import numpy as np
from numpy.typing import ArrayLike

from vvtlab._validate import check_bool, check_choice
from vvtlab.design._discrete import Method
from vvtlab.design._errors import DesignError
from vvtlab.design._export import (
    _NAME,
    _discrete,
    _limits,
    _matrices,
    anti_windup_gain,
    c_name,
    export_c,
)
from vvtlab.design._feedforward import EVVTFeedforward, HalfSpeedFeedforward
from vvtlab.design._lpv import GainScheduledController
from vvtlab.design._lpv_table import export_lpv_c, lpv_tables
from vvtlab.io import atomic_path, check_output

__all__ = ["FMI2_HEADERS", "FMUBuildError", "FMUExport", "FMUVariable", "export_fmu",
           "fmu_files", "write_fmu"]

Role = Literal["controller", "model"]
_ROLES = ("controller", "model")
#: The FMI 2.0 headers an FMU's sources include (Modelica Association, 2-Clause BSD).
FMI2_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
_CFLAGS = ("-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=hidden")

# SI base-unit exponents and factors of the units vvtlab's models carry (FMI 2.0 §2.2.2).
_BASE_UNITS: Mapping[str, str] = {
    "V": '<BaseUnit kg="1" m="2" s="-3" A="-1"/>',
    "deg": '<BaseUnit rad="1" factor="0.017453292519943295"/>',
    "degCA": '<BaseUnit rad="1" factor="0.017453292519943295"/>',  # crank degrees
    "°CA": '<BaseUnit rad="1" factor="0.017453292519943295"/>',
    "rpm": '<BaseUnit s="-1" rad="1" factor="0.10471975511965977"/>',
    "psi": '<BaseUnit kg="1" m="-1" s="-2" factor="6894.757293168361"/>',
    "s": '<BaseUnit s="1"/>',
}
_DEFAULT_UNITS = {"e": "deg", "phase": "deg", "y": "deg", "r": "deg", "rpm": "rpm",
                  "oil_psi": "psi", "u_ff": "rpm"}
_DEFAULT_TEXT = {
    "e": "tracking error e = r - y (reference minus measured cam phase)",
    "r": "cam phase reference",
    "rpm": "engine speed (scheduling variable)",
    "oil_psi": "oil pressure (scheduling variable)",
    "u_ff": "feedforward command, added to the feedback controller's output",
}


class FMUBuildError(DesignError):
    """The FMU's binary could not be built (no C compiler, or the compiler failed)."""


@dataclass(frozen=True)
class FMUVariable:
    """One scalar variable of ``modelDescription.xml``.

    Attributes
    ----------
    name : str
        The model's label (``e``, ``u``, ``rpm``, ``u_min``...).
    value_reference : int
    causality : {"input", "output", "parameter"}
    type : {"Real", "Boolean"}
    unit, description : str
        ``unit`` empty when unknown.
    start : float or bool or None
        Start value (inputs and parameters).
    """

    name: str
    value_reference: int
    causality: str
    type: str = "Real"
    unit: str = ""
    description: str = ""
    start: float | bool | None = None


@dataclass(frozen=True)
class FMUExport:
    """The files of an FMU (see :func:`fmu_files`).

    Attributes
    ----------
    model_identifier : str
        The C prefix, the binary's name and ``modelIdentifier``.
    guid : str
        ``{...}``: a UUID derived from the model description and the C sources, so the
        same model exported twice has the same GUID.
    dt : float
        Sample time = the fixed communication step, s.
    files : mapping of str to str
        Archive path -> text (``modelDescription.xml`` and ``sources/...``).
    variables : tuple of FMUVariable
    kind : str
        ``"state-space"``, ``"gain-scheduled"`` or ``"feedforward"``.
    anti_windup : str or None
        The C export's anti-windup scheme when there are limits.
    """

    model_identifier: str
    guid: str
    dt: float
    files: Mapping[str, str] = field(repr=False)
    variables: tuple[FMUVariable, ...]
    kind: str
    anti_windup: str | None = None

    @property
    def model_description(self) -> str:
        """The text of ``modelDescription.xml``."""
        return self.files["modelDescription.xml"]


@dataclass(frozen=True)
class _Plan:
    """What the wrapper needs to know about the exported C code."""

    ident: str
    dt: float
    kind: str
    c: Any  # CExport
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    feedthrough: np.ndarray  # (n_out, n_in) bool: output depends on input directly
    n_states: int
    limits: tuple[np.ndarray, np.ndarray] | None = None
    anti_windup: str | None = None
    steady_start: np.ndarray | None = None  # x0 = steady_start * first input (feedforward)
    start: tuple[float, ...] = ()


def _header_text(name: str) -> str:
    return resources.files("vvtlab.design").joinpath("fmi2_headers", name).read_text("utf-8")


def _plan(model: Any, *, ident: str, dt: float | None, method: Method, role: str,
          limits: tuple[ArrayLike, ArrayLike] | None) -> _Plan:
    where = "export_fmu"
    if isinstance(model, GainScheduledController):
        if limits is not None:
            raise ValueError(f"{where}: limits: the gain-scheduled C export has no output "
                             "limits; clamp the command in the model around the FMU")
        if dt is not None and abs(dt - model.dt) > 1e-12 * model.dt:
            raise ValueError(f"{where}: dt: the schedule runs at dt={model.dt}, not {dt}")
        num, den = lpv_tables(model)
        for label, arr in (("schedule numerator", num), ("schedule denominator", den)):
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{where}: {label} coefficients contain NaN or Inf")
        code = export_lpv_c(model, name=ident)
        b0 = bool(np.any(num[..., 0] != 0.0))  # u = x0 + b0(rpm, psi) e
        ft = np.array([[b0, b0, b0]])
        return _Plan(ident, model.dt, "gain-scheduled", code, ("e", "rpm", "oil_psi"),
                     ("u",), ft, model.n_states,
                     start=(0.0, model.rpms[0], model.pressures[0]))
    x0 = None
    if isinstance(model, EVVTFeedforward | HalfSpeedFeedforward):
        if limits is not None:
            raise ValueError(f"{where}: limits apply to the feedback controller, not to a "
                             "feedforward term")
        sys, x0 = model.linear_form()
        kind, ff_dt = "feedforward", model.dt
        if dt is not None and abs(dt - ff_dt) > 1e-12 * ff_dt:
            raise ValueError(f"{where}: dt: the feedforward runs at dt={ff_dt}, not {dt}")
        dt = None
        model = sys
    else:
        kind = "state-space"
    try:
        k = _discrete(model, dt, method)
        D = _matrices(k)[3]
    except (TypeError, ValueError) as exc:
        raise type(exc)(f"{where}: {exc}") from None
    if len(set(k.input_labels) | set(k.output_labels)) != k.ninputs + k.noutputs:
        raise ValueError(f"{where}: input and output names must differ, got inputs "
                         f"{list(k.input_labels)} and outputs {list(k.output_labels)}")
    lim_checked = _limits(limits, k.noutputs)
    lim = None if lim_checked is None else (lim_checked[0], lim_checked[1])
    code = export_c(k, name=ident, limits=limits,
                    what="model" if role == "model" else "controller")
    scheme = anti_windup_gain(k)[1] if lim is not None and k.nstates else None
    ft = D != 0.0  # the clamp depends on the limits (parameters), never on more inputs
    return _Plan(ident, float(k.dt), kind, code, tuple(k.input_labels), tuple(k.output_labels),
                 ft, k.nstates, limits=lim, anti_windup=scheme, steady_start=x0,
                 start=tuple(0.0 for _ in k.input_labels))


def _variables(p: _Plan, units: Mapping[str, str], text: Mapping[str, str], role: str
               ) -> tuple[FMUVariable, ...]:
    out: list[FMUVariable] = []
    vr = 0
    for name, start in zip(p.inputs, p.start, strict=True):
        out.append(FMUVariable(name, vr, "input", unit=units.get(name, ""),
                               description=text.get(name, f"{role} input {name}"),
                               start=float(start)))
        vr += 1
    for name in p.outputs:
        default = ("controller command" if role == "controller" and p.kind != "feedforward"
                   else f"{role} output {name}")
        out.append(FMUVariable(name, vr, "output", unit=units.get(name, ""),
                               description=text.get(name, default)))
        vr += 1
    if p.limits is not None:
        for i, name in enumerate(p.outputs):
            for side, vals in (("min", p.limits[0]), ("max", p.limits[1])):
                out.append(FMUVariable(f"{name}_{side}", vr, "parameter",
                                       unit=units.get(name, ""),
                                       description=f"output limit: {name} is clamped "
                                       f"{'from below' if side == 'min' else 'from above'} "
                                       "(tunable)", start=float(vals[i])))
                vr += 1
        if p.n_states:
            out.append(FMUVariable("anti_windup", vr, "parameter", type="Boolean",
                                   description=f"anti-windup ({p.anti_windup}): the state "
                                   "follows the clamped output; false = a plain clamp",
                                   start=True))
    return tuple(out)


def _num(v: float) -> str:
    return repr(float(v))


def _model_description(p: _Plan, variables: Sequence[FMUVariable], guid: str, *,
                       model_name: str, description: str, sources: Sequence[str]) -> str:
    units = sorted({v.unit for v in variables if v.unit})
    lines = ['<?xml version="1.0" encoding="UTF-8"?>\n',
             f'<fmiModelDescription fmiVersion="2.0" modelName={quoteattr(model_name)} '
             f'guid="{guid}" description={quoteattr(description)} generationTool="vvtlab" '
             'variableNamingConvention="flat" numberOfEventIndicators="0">\n',
             f'  <CoSimulation modelIdentifier="{p.ident}" '
             'canHandleVariableCommunicationStepSize="false" canGetAndSetFMUstate="true" '
             'canSerializeFMUstate="false" providesDirectionalDerivative="false">\n'
             '    <SourceFiles>\n']
    lines += [f'      <File name="{s}"/>\n' for s in sources]
    lines.append("    </SourceFiles>\n  </CoSimulation>\n")
    if units:
        lines.append("  <UnitDefinitions>\n")
        for u in units:
            base = _BASE_UNITS.get(u)
            lines.append(f"    <Unit name={quoteattr(u)}>{base}</Unit>\n" if base else
                         f"    <Unit name={quoteattr(u)}/>\n")
        lines.append("  </UnitDefinitions>\n")
    lines.append(f'  <DefaultExperiment startTime="0.0" stepSize="{_num(p.dt)}"/>\n'
                 "  <ModelVariables>\n")
    for v in variables:
        attrs = (f'name={quoteattr(v.name)} valueReference="{v.value_reference}" '
                 f'causality="{v.causality}" ')
        if v.causality == "parameter":
            attrs += 'variability="tunable" initial="exact"'
        elif v.causality == "output":
            attrs += 'variability="discrete" initial="calculated"'
        else:  # sampled by the FMU at each communication point
            attrs += 'variability="continuous"'
        attrs += f" description={quoteattr(v.description)}"
        inner = ""
        if v.type == "Boolean":
            inner = f'<Boolean start="{"true" if v.start else "false"}"/>'
        else:
            unit = f" unit={quoteattr(v.unit)}" if v.unit else ""
            start = f' start="{_num(float(v.start))}"' if v.start is not None else ""
            inner = f"<Real{unit}{start}/>"
        lines.append(f"    <ScalarVariable {attrs}>{inner}</ScalarVariable>\n")
    lines.append("  </ModelVariables>\n  <ModelStructure>\n    <Outputs>\n")
    n_in = len(p.inputs)
    for i in range(len(p.outputs)):
        deps = [str(j + 1) for j in range(n_in) if p.feedthrough[i, j]]
        kinds = " ".join("dependent" for _ in deps)
        lines.append(f'      <Unknown index="{n_in + i + 1}" dependencies="{" ".join(deps)}"'
                     + (f' dependenciesKind="{kinds}"' if deps else "") + "/>\n")
    lines.append("    </Outputs>\n    <InitialUnknowns>\n")
    params = [str(k + 1) for k, v in enumerate(variables) if v.causality == "parameter"]
    for i in range(len(p.outputs)):
        deps = [str(j + 1) for j in range(n_in) if p.feedthrough[i, j]] + params
        lines.append(f'      <Unknown index="{n_in + i + 1}" dependencies="{" ".join(deps)}"/>\n')
    lines.append("    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>\n")
    return "".join(lines)


# ---------------------------------------------------------------------------------------
# the FMI 2.0 wrapper (generated C)

_WRAPPER = r"""/* @ID@_fmi2.c: FMI 2.0 co-simulation wrapper generated by vvtlab around @ID@.c.
 * @ID@.c / @ID@.h are the C export of the same model, unchanged; this file only keeps
 * one instance's state struct and its inputs, and calls @ID@_init / @ID@_step once per
 * communication step (fixed, = the sample time @DT@ s).  Outputs at a communication
 * point are computed from a copy of the state, so reading them does not advance it. */
#include <stddef.h>
#include <string.h>
#include "fmi2Functions.h"
#include "@ID@.h"

#define @UP@_FMI2_GUID "@GUID@"
#define @UP@_FMI2_NIN @NIN@
#define @UP@_FMI2_NOUT @NOUT@
#define @UP@_FMI2_DT @DT@

typedef struct {
    @ID@_state s;
    fmi2Real in[@UP@_FMI2_NIN];
    fmi2Real out[@UP@_FMI2_NOUT];
    fmi2Real time;
    int outdated;
    int started;
    int mode; /* 0 instantiated, 1 initialization, 2 stepping, 3 terminated */
    fmi2CallbackFunctions cb;
    char name[64];
} @ID@_fmi2_instance;

static void @ID@_fmi2_log(@ID@_fmi2_instance *c, fmi2Status status, const char *msg)
{
    if (c != NULL && c->cb.logger != NULL)
        c->cb.logger(c->cb.componentEnvironment, c->name, status,
                     status == fmi2OK ? "logAll" : "logStatusError", "%s", msg);
}

static void @ID@_fmi2_reset(@ID@_fmi2_instance *c)
{
    int i;
@INIT@
    for (i = 0; i < @UP@_FMI2_NIN; ++i) c->in[i] = @ID@_fmi2_start[i];
    c->time = 0.0;
    c->outdated = 1;
    c->started = 0;
    c->mode = 0;
}

static void @ID@_fmi2_first_tick(@ID@_fmi2_instance *c)
{
    if (c->started) return;
    c->started = 1;
@START@
}

static void @ID@_fmi2_outputs(@ID@_fmi2_instance *c)
{
    @ID@_state t;
    if (!c->outdated) return;
    @ID@_fmi2_first_tick(c);
    t = c->s;
@OUTPUT@
    c->outdated = 0;
}

static void @ID@_fmi2_advance(@ID@_fmi2_instance *c)
{
@ADVANCE@
    c->outdated = 1;
}

static fmi2Real *@ID@_fmi2_real(@ID@_fmi2_instance *c, fmi2ValueReference vr)
{
    if (vr < @UP@_FMI2_NIN) return &c->in[vr];
    if (vr < @UP@_FMI2_NIN + @UP@_FMI2_NOUT) return &c->out[vr - @UP@_FMI2_NIN];
    switch (vr) {
@REALPARAMS@
    default: return NULL;
    }
}

static int *@ID@_fmi2_bool(@ID@_fmi2_instance *c, fmi2ValueReference vr)
{
    (void)c;
    switch (vr) {
@BOOLPARAMS@
    default: return NULL;
    }
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    (void)c; (void)loggingOn; (void)nCategories; (void)categories;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    @ID@_fmi2_instance *c;
    (void)fmuResourceLocation; (void)visible; (void)loggingOn;
    if (functions == NULL || functions->allocateMemory == NULL || functions->freeMemory == NULL)
        return NULL;
    if (fmuType != fmi2CoSimulation || fmuGUID == NULL || strcmp(fmuGUID, @UP@_FMI2_GUID) != 0) {
        if (functions->logger != NULL)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                              "logStatusError", "%s",
                              fmuType != fmi2CoSimulation
                              ? "@ID@: this FMU is for co-simulation only"
                              : "@ID@: GUID does not match modelDescription.xml");
        return NULL;
    }
    c = (@ID@_fmi2_instance *)functions->allocateMemory(1, sizeof(@ID@_fmi2_instance));
    if (c == NULL) return NULL;
    c->cb = *functions;
    c->name[0] = '\0';
    if (instanceName != NULL) {
        strncpy(c->name, instanceName, sizeof(c->name) - 1);
        c->name[sizeof(c->name) - 1] = '\0';
    }
    @ID@_fmi2_reset(c);
    return c;
}

void fmi2FreeInstance(fmi2Component c)
{
    @ID@_fmi2_instance *inst = (@ID@_fmi2_instance *)c;
    if (inst != NULL) inst->cb.freeMemory(inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    @ID@_fmi2_instance *inst = (@ID@_fmi2_instance *)c;
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    if (inst == NULL) return fmi2Error;
    inst->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    @ID@_fmi2_instance *inst = (@ID@_fmi2_instance *)c;
    if (inst == NULL) return fmi2Error;
    inst->mode = 1;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    @ID@_fmi2_instance *inst = (@ID@_fmi2_instance *)c;
    if (inst == NULL) return fmi2Error;
    inst->mode = 2;
    inst->outdated = 1;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    @ID@_fmi2_instance *inst = (@ID@_fmi2_instance *)c;
    if (inst == NULL) return fmi2Error;
    inst->mode = 3;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    @ID@_fmi2_instance *inst = (@ID@_fmi2_instance *)c;
    if (inst == NULL) return fmi2Error;
    @ID@_fmi2_reset(inst);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    @ID@_fmi2_instance *inst = (@ID@_fmi2_instance *)c;
    size_t i;
    if (inst == NULL) return fmi2Error;
    if (nvr > 0 && (vr == NULL || value == NULL)) return fmi2Error;
    @ID@_fmi2_outputs(inst);
    for (i = 0; i < nvr; ++i) {
        fmi2Real *p = @ID@_fmi2_real(inst, vr[i]);
        if (p == NULL) {
            @ID@_fmi2_log(inst, fmi2Error, "fmi2GetReal: unknown value reference");
            return fmi2Error;
        }
        value[i] = *p;
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    @ID@_fmi2_instance *inst = (@ID@_fmi2_instance *)c;
    size_t i;
    if (inst == NULL) return fmi2Error;
    if (nvr > 0 && (vr == NULL || value == NULL)) return fmi2Error;
    for (i = 0; i < nvr; ++i) {
        fmi2Real *p = @ID@_fmi2_real(inst, vr[i]);
        if (p == NULL || (vr[i] >= @UP@_FMI2_NIN && vr[i] < @UP@_FMI2_NIN + @UP@_FMI2_NOUT)) {
            @ID@_fmi2_log(inst, fmi2Error, "fmi2SetReal: not an input or parameter");
            return fmi2Error;
        }
        *p = value[i];
    }
    inst->outdated = 1;
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    (void)vr; (void)value;
    return (c != NULL && nvr == 0) ? fmi2OK : fmi2Error;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    (void)vr; (void)value;
    return (c != NULL && nvr == 0) ? fmi2OK : fmi2Error;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    @ID@_fmi2_instance *inst = (@ID@_fmi2_instance *)c;
    size_t i;
    if (inst == NULL) return fmi2Error;
    for (i = 0; i < nvr; ++i) {
        int *p = @ID@_fmi2_bool(inst, vr[i]);
        if (p == NULL) return fmi2Error;
        value[i] = *p ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    @ID@_fmi2_instance *inst = (@ID@_fmi2_instance *)c;
    size_t i;
    if (inst == NULL) return fmi2Error;
    for (i = 0; i < nvr; ++i) {
        int *p = @ID@_fmi2_bool(inst, vr[i]);
        if (p == NULL) return fmi2Error;
        *p = value[i] ? 1 : 0;
    }
    inst->outdated = 1;
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    (void)vr; (void)value;
    return (c != NULL && nvr == 0) ? fmi2OK : fmi2Error;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    (void)vr; (void)value;
    return (c != NULL && nvr == 0) ? fmi2OK : fmi2Error;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    @ID@_fmi2_instance *inst = (@ID@_fmi2_instance *)c, *copy;
    if (inst == NULL || FMUstate == NULL) return fmi2Error;
    copy = (@ID@_fmi2_instance *)*FMUstate;
    if (copy == NULL) {
        copy = (@ID@_fmi2_instance *)inst->cb.allocateMemory(1, sizeof(@ID@_fmi2_instance));
        if (copy == NULL) return fmi2Error;
    }
    *copy = *inst;
    *FMUstate = copy;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    @ID@_fmi2_instance *inst = (@ID@_fmi2_instance *)c;
    if (inst == NULL || FMUstate == NULL) return fmi2Error;
    *inst = *(const @ID@_fmi2_instance *)FMUstate;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    @ID@_fmi2_instance *inst = (@ID@_fmi2_instance *)c;
    if (inst == NULL || FMUstate == NULL) return fmi2Error;
    if (*FMUstate != NULL) inst->cb.freeMemory(*FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    (void)c; (void)FMUstate; (void)size;
    return fmi2Error;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size)
{
    (void)c; (void)FMUstate; (void)serializedState; (void)size;
    return fmi2Error;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate)
{
    (void)c; (void)serializedState; (void)size; (void)FMUstate;
    return fmi2Error;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c,
                                        const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    (void)c; (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown;
    (void)dvKnown; (void)dvUnknown;
    return fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[])
{
    (void)c; (void)vr; (void)nvr; (void)order; (void)value;
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[])
{
    (void)c; (void)vr; (void)nvr; (void)order; (void)value;
    return fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    @ID@_fmi2_instance *inst = (@ID@_fmi2_instance *)c;
    fmi2Real h = communicationStepSize;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (inst == NULL) return fmi2Error;
    if (h - @UP@_FMI2_DT > 1e-9 * @UP@_FMI2_DT || @UP@_FMI2_DT - h > 1e-9 * @UP@_FMI2_DT) {
        @ID@_fmi2_log(inst, fmi2Error, "fmi2DoStep: the communication step must equal the sample "
                                 "time @DT@ s (one tick per step)");
        return fmi2Error;
    }
    @ID@_fmi2_outputs(inst);
    @ID@_fmi2_advance(inst);
    inst->time = currentCommunicationPoint + h;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    (void)c;
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    @ID@_fmi2_instance *inst = (@ID@_fmi2_instance *)c;
    if (inst == NULL || value == NULL) return fmi2Error;
    if (s == fmi2LastSuccessfulTime) {
        *value = inst->time;
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}
"""


def _wrapper(p: _Plan, variables: Sequence[FMUVariable], guid: str) -> str:
    ident = p.ident
    n_in, n_out = len(p.inputs), len(p.outputs)
    start = ", ".join(_num(v) for v in p.start)
    if p.kind == "gain-scheduled":
        init = (f"    {ident}_init(&c->s, {_num(p.start[1])}, {_num(p.start[2])});")
        output = (f"    {ident}_schedule(&t, c->in[1], c->in[2]);\n"
                  f"    c->out[0] = {ident}_step(&t, c->in[0]);")
        advance = (f"    {ident}_schedule(&c->s, c->in[1], c->in[2]);\n"
                   f"    (void){ident}_step(&c->s, c->in[0]);")
    else:
        init = f"    {ident}_init(&c->s);"
        output = f"    {ident}_step(&t, c->in, c->out);"
        advance = (f"    {{\n        fmi2Real u[@UP@_FMI2_NOUT];\n"
                   f"        {ident}_step(&c->s, c->in, u);\n    }}")
    first = "    (void)c;"
    if p.steady_start is not None and p.n_states:
        vals = ", ".join(_num(v) for v in p.steady_start)
        first = ("    /* the filter starts in steady state at the first reference */\n"
                 f"    {{\n        static const fmi2Real x_per_r[{p.n_states}] = {{{vals}}};\n"
                 "        int i;\n"
                 f"        for (i = 0; i < {p.n_states}; ++i) c->s.x[i] = x_per_r[i] * c->in[0];\n"
                 "    }")
    real_params, bool_params = [], []
    limits = [v for v in variables if v.causality == "parameter" and v.type == "Real"]
    for j, v in enumerate(limits):  # (min, max) of output 0, then of output 1, ...
        real_params.append(f"    case {v.value_reference}: return "
                           f"&c->s.{'lo' if j % 2 == 0 else 'hi'}[{j // 2}];")
    for v in variables:
        if v.causality == "parameter" and v.type == "Boolean":
            bool_params.append(f"    case {v.value_reference}: return &c->s.anti_windup;")
    text = _WRAPPER
    static_start = (f"static const fmi2Real {ident}_fmi2_start[{ident.upper()}_FMI2_NIN] = "
                    f"{{{start}}};\n\n")
    text = text.replace("static void @ID@_fmi2_log(", static_start + "static void @ID@_fmi2_log(",
                        1)
    for key, val in (("@INIT@", init), ("@OUTPUT@", output), ("@ADVANCE@", advance),
                     ("@START@", first), ("@REALPARAMS@", "\n".join(real_params)),
                     ("@BOOLPARAMS@", "\n".join(bool_params)), ("@NIN@", str(n_in)),
                     ("@NOUT@", str(n_out)), ("@DT@", _num(p.dt)), ("@GUID@", guid),
                     ("@ID@", ident), ("@UP@", ident.upper())):
        text = text.replace(key, val)
    return text


def _guid(*parts: str) -> str:
    digest = hashlib.sha256("\0".join(parts).encode("utf-8")).hexdigest()
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"vvtlab-fmu:{digest}")) + "}"


def fmu_files(model: Any, *, name: str = "vvt_ctrl", dt: float | None = None,
              method: Method = "tustin", role: Role = "controller",
              limits: tuple[ArrayLike, ArrayLike] | None = None,
              units: Mapping[str, str] | None = None,
              descriptions: Mapping[str, str] | None = None,
              model_name: str | None = None) -> FMUExport:
    """The text files of an FMI 2.0 co-simulation FMU (no compilation).

    Parameters
    ----------
    model : control.StateSpace, control.TransferFunction, GainScheduledController,
        EVVTFeedforward or HalfSpeedFeedforward
        A controller ``e -> u`` (OCC, LQG, P/PI/PD...), an identified plant
        (``role="model"``, e.g. ``u -> phase``), a gain schedule (FMU inputs ``e``,
        ``rpm``, ``oil_psi``) or a feedforward term (inputs ``r``, ``rpm``; output
        ``u_ff``).  Continuous LTI models are discretized at ``dt`` by ``method``.
    name : str
        ``modelIdentifier``: the C prefix of the exported code and the binary's name.
    dt : float, optional
        Sample time, s: required for a continuous model, checked for a discrete one.
    method : {"tustin", "zoh"}
    role : {"controller", "model"}
        What the variables' descriptions and the C header call it.
    limits : (lo, hi), optional
        Output limits with anti-windup, as in :func:`export_c`; in the FMU they are the
        tunable parameters ``<output>_min``, ``<output>_max`` (and ``anti_windup``).
    units, descriptions : mapping, optional
        Unit and description per variable name (defaults: ``e``, ``phase`` in ``deg``
        (crank degrees), ``rpm`` in ``rpm``, ``oil_psi`` in ``psi``).
    model_name : str, optional
        ``modelName`` (default ``name``).

    Returns
    -------
    FMUExport
        ``files["sources/<name>.c"]`` and ``.h`` equal :func:`export_c` ``(model,
        name=name)`` (or :func:`export_lpv_c`) byte for byte.

    Examples
    --------
    >>> from vvtlab.design import fmu_files, pi_controller
    >>> f = fmu_files(pi_controller(0.2, 0.1), name="k_pi", dt=0.005, limits=(0.0, 5.0))
    >>> [v.name for v in f.variables]
    ['e', 'u', 'u_min', 'u_max', 'anti_windup']
    >>> sorted(f.files)[:2]
    ['modelDescription.xml', 'sources/fmi2FunctionTypes.h']
    """
    if not isinstance(name, str) or not _NAME.match(name):
        raise ValueError(f"export_fmu: name must be a C identifier, got {name!r}")
    check_choice(role, "export_fmu: role", _ROLES)
    check_choice(method, "export_fmu: method", ("tustin", "zoh"))
    plan = _plan(model, ident=name, dt=dt, method=method, role=str(role), limits=limits)
    unit_map = {**_DEFAULT_UNITS, **dict(units or {})}
    text = {**_DEFAULT_TEXT, **dict(descriptions or {})}
    variables = _variables(plan, unit_map, text, role)
    sources = (f"{name}.c", f"{name}_fmi2.c")
    what = {"state-space": f"discrete {role}", "gain-scheduled":
            "gain-scheduled controller (rpm, oil pressure)", "feedforward": "feedforward"}
    desc = (f"{what[plan.kind]} exported by vvtlab, {', '.join(plan.inputs)} -> "
            f"{', '.join(plan.outputs)}, sample time {plan.dt!r} s"
            + (f", output limits with anti-windup ({plan.anti_windup})"
               if plan.anti_windup else ", output limits" if plan.limits is not None else ""))
    mname = model_name if model_name is not None else name
    md_template = _model_description(plan, variables, "@GUID@", model_name=mname,
                                     description=desc, sources=sources)
    wrap_template = _wrapper(plan, variables, "@GUID@")
    guid = _guid(md_template, wrap_template, plan.c.header, plan.c.source)
    files = {"modelDescription.xml": md_template.replace("@GUID@", guid),
             f"sources/{name}.h": plan.c.header, f"sources/{name}.c": plan.c.source,
             f"sources/{name}_fmi2.c": wrap_template.replace("@GUID@", guid)}
    for h in FMI2_HEADERS:
        files[f"sources/{h}"] = _header_text(h)
    return FMUExport(model_identifier=name, guid=guid, dt=plan.dt,
                     files=MappingProxyType(dict(sorted(files.items()))), variables=variables,
                     kind=plan.kind, anti_windup=plan.anti_windup)


def _platform() -> tuple[str, str]:
    system, machine = platform.system(), platform.machine().lower()
    bits64 = machine in ("x86_64", "amd64", "aarch64", "arm64")
    if system == "Linux":
        return ("linux64" if bits64 else "linux32"), ".so"
    if system == "Darwin":
        return "darwin64", ".dylib"
    raise FMUBuildError(f"export_fmu: binary: no FMI 2.0 platform name for {system} "
                        f"{machine}; write a sources-only FMU (binary=False, CLI "
                        "--sources-only) and build it there")


def _compiler() -> str:
    cc = os.environ.get("CC") or "cc"
    found = shutil.which(cc)
    if found is None:
        raise FMUBuildError(f"export_fmu: binary: no C compiler: {cc!r} is not on PATH; "
                            "install one (e.g. gcc) or write a sources-only FMU "
                            "(binary=False, CLI --sources-only)")
    return found


def _build(export: FMUExport, folder: Path) -> tuple[str, bytes]:
    plat, ext = _platform()
    cc = _compiler()
    src = folder / "sources"
    src.mkdir()
    for rel, text in export.files.items():
        if rel.startswith("sources/"):
            (folder / rel).write_text(text, encoding="utf-8")
    lib = folder / f"{export.model_identifier}{ext}"
    cmd = [cc, *_CFLAGS, "-I", str(src), "-o", str(lib),
           *(str(src / f) for f in (f"{export.model_identifier}.c",
                                    f"{export.model_identifier}_fmi2.c"))]
    try:
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise FMUBuildError(f"export_fmu: binary: {cc} failed to run: {exc}") from None
    if res.returncode != 0:
        first = (res.stderr or res.stdout).strip().splitlines()[:3]
        raise FMUBuildError(f"export_fmu: binary: {cc} failed (exit {res.returncode}): "
                            + " / ".join(first))
    return f"binaries/{plat}/{export.model_identifier}{ext}", lib.read_bytes()


def _zip(path: Path, export: FMUExport, binary: tuple[str, bytes] | None) -> None:
    # fixed time stamps: the same model gives the same archive members
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for rel, text in export.files.items():
            info = zipfile.ZipInfo(rel, date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, text.encode("utf-8"))
        if binary is not None:
            info = zipfile.ZipInfo(binary[0], date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o755 << 16
            zf.writestr(info, binary[1])


def write_fmu(export: FMUExport, path: str | os.PathLike[str], *, binary: bool = True) -> Path:
    """Write ``export`` as an ``.fmu`` archive atomically (all of it or nothing).

    With ``binary=True`` the sources are compiled first by the system C compiler
    (``$CC``, else ``cc``) into ``binaries/<platform>/<id>.so``; no compiler raises
    :class:`FMUBuildError` before anything is written.
    """
    check_bool(binary, "write_fmu: binary")
    target = Path(path)
    if target.suffix.lower() != ".fmu":
        raise ValueError(f"write_fmu: path must end in .fmu, got {target.name!r}")
    check_output(target)  # refused before the compiler runs
    with tempfile.TemporaryDirectory(prefix="vvtlab-fmu-") as tmp:
        built = _build(export, Path(tmp)) if binary else None
        with atomic_path(target) as out:
            _zip(out, export, built)
    return target


def export_fmu(model: Any, path: str | os.PathLike[str], *, name: str | None = None,
               dt: float | None = None, method: Method = "tustin", role: Role = "controller",
               limits: tuple[ArrayLike, ArrayLike] | None = None,
               units: Mapping[str, str] | None = None,
               descriptions: Mapping[str, str] | None = None,
               binary: bool = True) -> FMUExport:
    """Export a controller or an identified model as an FMI 2.0 co-simulation FMU.

    :func:`fmu_files` (see it for ``model``, ``dt``, ``method``, ``role``, ``limits``,
    ``units`` and ``descriptions``) written by :func:`write_fmu`.  ``name`` (the
    ``modelIdentifier`` and C prefix) defaults to the file's stem (:func:`c_name`).

    Returns
    -------
    FMUExport

    Examples
    --------
    >>> import os, tempfile
    >>> from vvtlab.design import export_fmu, thesis_occ
    >>> path = os.path.join(tempfile.mkdtemp(), "K.fmu")
    >>> f = export_fmu(thesis_occ("3.33").controller, path, dt=0.005, binary=False)
    >>> f.model_identifier, [v.name for v in f.variables]
    ('K', ['e', 'u'])
    """
    ident = c_name(path) if name is None else name
    export = fmu_files(model, name=ident, dt=dt, method=method, role=role, limits=limits,
                       units=units, descriptions=descriptions)
    write_fmu(export, path, binary=binary)
    return export
