"""The compartment figure of docs/model.md (antig.plots.plot_connection_diagram)."""

from pathlib import Path

from matplotlib.text import Annotation

from antig.model import load_model
from antig.plots import plot_connection_diagram

ROOT = Path(__file__).resolve().parents[1]


def test_every_compartment_and_connection_is_drawn(tmp_path):
    spec = load_model("reference-adult")
    fig = plot_connection_diagram(spec, tmp_path / "c.png")
    ax = fig.axes[0]
    boxes = {t.get_gid() for t in ax.texts if t.get_gid() and not isinstance(t, Annotation)}
    assert boxes == set(spec.compartments) | {"lv"}
    arrows = {a.get_gid() for a in ax.get_children() if isinstance(a, Annotation)}
    expected = {f"conn:{k}" for k in spec.connections} | {"conn:right_heart", "conn:mitral", "conn:aortic"}
    assert arrows == expected
    # boxes sit at the compartments' heights (the figure's vertical axis is the body axis)
    for t in ax.texts:
        if t.get_gid() in spec.compartments:
            assert t.get_position()[1] == spec.compartments[t.get_gid()].height
    assert (tmp_path / "c.png").stat().st_size > 10_000


def test_model_doc_embeds_the_figure():
    assert (ROOT / "docs" / "img" / "compartments.png").exists()
    assert "](img/compartments.png)" in (ROOT / "docs" / "model.md").read_text()
