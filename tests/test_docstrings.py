"""Every public function and class of antig has a docstring (issue 7: numpydoc style)."""

import importlib
import inspect
import pkgutil

import antig

SKIP_MODULES = {"antig.__main__"}


def _public_callables():
    for info in pkgutil.walk_packages(antig.__path__, "antig."):
        if info.name in SKIP_MODULES:
            continue
        mod = importlib.import_module(info.name)
        names = getattr(mod, "__all__", None)
        if names is None:
            names = [n for n, v in vars(mod).items() if not n.startswith("_") and getattr(v, "__module__", None) == mod.__name__]
        for n in names:
            obj = getattr(mod, n, None)
            if (inspect.isfunction(obj) or inspect.isclass(obj)) and getattr(obj, "__module__", "").startswith("antig"):
                yield f"{info.name}.{n}", obj


def test_every_public_callable_has_a_docstring():
    missing = [name for name, obj in _public_callables() if not (obj.__doc__ or "").strip()]
    assert not missing, missing


def test_modules_have_docstrings():
    missing = []
    for info in pkgutil.walk_packages(antig.__path__, "antig."):
        if info.name in SKIP_MODULES:  # importing it runs the command line
            continue
        mod = importlib.import_module(info.name)
        if not (mod.__doc__ or "").strip():
            missing.append(info.name)
    assert not missing, missing


# --- numpydoc sections ------------------------------------------------------------------
# A public function with arguments documents them under "Parameters" (each by name), and
# one that returns a value has "Returns". The functions below predate the rule and do not
# comply yet; the list may only shrink: the test fails for a new offender and also when a
# listed function is fixed, so that it is removed from here (a ratchet, not a waiver).
KNOWN_INCOMPLETE = {
    "antig.model.calibrate.fit_group_stiffness", "antig.model.calibrate.group_compliance",
    "antig.model.calibrate.sphere_stiffness_for", "antig.model.calibrate.tube_distensibility",
    "antig.model.calibrate.vessel_count", "antig.model.dae.free_parameter_names",
    "antig.model.heart.activation_exponent", "antig.model.heart.lv_pressure",
    "antig.model.heart.right_stroke_volume", "antig.model.reflex.static_curve",
    "antig.model.steady.volume_guess", "antig.model.suit.bladder_rate",
    "antig.model.suit.pressure_breathing", "antig.model.suit.standard_valve",
    "antig.ocp.export.valve_table",
    "antig.ocp.export.prepare_out_dir", "antig.ocp.export.valve_table_check",
    "antig.ocp.export.sha256_of", "antig.ocp.export.package_versions",
    "antig.ocp.export.public_status",
    "antig.ocp.solve.load_optimization_problem", "antig.ocp.solve.schedule_from_knots",
    "antig.ocp.transcription.effort_of", "antig.ocp.transcription.build_transcription",
    "antig.reports.format_wall_table", "antig.walls.vessel_pressure_from_volume",
    "antig.smooth.smooth_clip", "antig.smooth.smooth_diode", "antig.smooth.smooth_max0",
    "antig.smooth.smooth_step", "antig.smooth.softplus",
    "antig.walls.collapsible_vein_pressure", "antig.walls.sphere_dp_dR1",
    "antig.walls.sphere_inertia_pressure", "antig.walls.sphere_invariant_I2",
    "antig.walls.sphere_radius", "antig.walls.sphere_stretches",
    "antig.walls.sphere_transmural_pressure", "antig.walls.sphere_volume",
    "antig.walls.tube_dp_dR1", "antig.walls.tube_invariant_I2", "antig.walls.tube_stretches",
    "antig.walls.tube_transmural_pressure", "antig.walls.tube_wall_frequency",
    "antig.walls.ventricle_pressure_from_volume", "antig.walls.vessel_radius",
    "antig.walls.vessel_volume",
}


def _section(doc: str, title: str) -> str | None:
    """The body of a numpydoc section (up to the next underlined title), or None."""
    lines = inspect.cleandoc(doc).splitlines()
    for i in range(len(lines) - 1):
        if lines[i].strip() == title and set(lines[i + 1].strip()) == {"-"}:
            body = []
            for j in range(i + 2, len(lines)):
                if j + 1 < len(lines) and lines[j + 1].strip() and set(lines[j + 1].strip()) == {"-"}:
                    break
                body.append(lines[j])
            return "\n".join(body)
    return None


def _numpydoc_problems(obj) -> list[str]:
    doc = obj.__doc__ or ""
    sig = inspect.signature(obj)
    params = [p for p in sig.parameters.values()
              if p.name not in ("self", "cls") and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]
    problems = []
    if params:
        body = _section(doc, "Parameters")
        if body is None:
            problems.append("no Parameters section")
        else:
            entries = " ".join(ln.split(":")[0] for ln in body.splitlines() if ln and not ln[0].isspace())
            names = {n.strip() for n in entries.replace(",", " ").split()}
            undocumented = [p.name for p in params if p.name not in names]
            if undocumented:
                problems.append(f"parameters not documented: {undocumented}")
    ret = sig.return_annotation
    if ret not in (inspect.Signature.empty, None, "None") and _section(doc, "Returns") is None \
            and _section(doc, "Yields") is None:
        problems.append("no Returns section")
    return problems


def test_public_functions_have_numpydoc_sections():
    bad = {name: probs for name, obj in _public_callables()
           if inspect.isfunction(obj) and (probs := _numpydoc_problems(obj))}
    new = {k: v for k, v in bad.items() if k not in KNOWN_INCOMPLETE}
    fixed = sorted(KNOWN_INCOMPLETE - set(bad))
    assert not new, f"public functions without numpydoc sections: {new}"
    assert not fixed, f"now complete, remove from KNOWN_INCOMPLETE: {fixed}"


def test_section_parser_detects_a_missing_parameter():
    # the checker itself: an undocumented argument and a missing Returns are reported
    def f(a, b) -> float:
        """Summary.

        Parameters
        ----------
        a : float
            Something, s.
        """

    assert _numpydoc_problems(f) == ["parameters not documented: ['b']", "no Returns section"]


def test_simulate_and_solve_docstrings_state_units():
    from antig.ocp.solve import solve_problem
    from antig.simulate import simulate

    for fn, needed in ((simulate, ("s", "mmHg", "mL", "1/min", "L/min")),
                       (solve_problem, ("s", "mmHg", "kPa", "kPa^2"))):
        words = set((fn.__doc__ or "").replace(",", " ").replace(")", " ").replace("(", " ").split())
        missing = [u for u in needed if u not in words]
        assert not missing, f"{fn.__name__}: docstring does not give the units {missing}"
