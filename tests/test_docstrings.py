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
# one that returns a value has "Returns". Enforced for the modules a first-time user calls
# (the README, the notebooks). The internal modules (walls, model assembly, transcription,
# export, ...) are not enforced yet: 54 of their public functions lacked a section when
# this test was written; add a module to API_MODULES once its owner has completed it.
API_MODULES = ("antig.simulate", "antig.problem", "antig.validate", "antig.profiles",
               "antig.plots", "antig.units", "antig.datasets")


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


def test_api_functions_have_numpydoc_sections():
    checked = [(name, obj) for name, obj in _public_callables()
               if inspect.isfunction(obj) and name.rsplit(".", 1)[0] in API_MODULES]
    assert len(checked) > 30  # the filter found the API (a renamed module would empty it)
    bad = {name: probs for name, obj in checked if (probs := _numpydoc_problems(obj))}
    assert not bad, f"public functions without numpydoc sections: {bad}"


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
