"""``python -m benchmarks solve --merge``: later files win section by section, except that
``sizes`` merge per size, ``fastpaths`` and ``baselines`` at the same size merge per
variant and per baseline, and a fitted
exponent survives a later run that fits none (one size). Two small results files, written
by hand, whose merge is known; their sizes avoid the targets' 300 intervals."""

import json

from benchmarks.solve import NAME, merge


def _write(path, section):
    path.write_text(json.dumps({"benchmarks": {NAME: section}}))
    return path


def test_merge_keeps_sizes_variants_and_exponent(tmp_path):
    old = {"started": "a", "settings": {"only": ["sizes", "fastpaths"]},
           "sizes": {"100": {"v": 1}, "1000": {"v": 2}},
           "fastpaths": {"intervals": 200, "variants": {"default": {"v": 1}, "structured": {"v": 2}}},
           "resolve": {"v": "old"}, "solve_exponent_cpu": 1.05, "machine": "m1"}
    new = {"started": "b", "settings": {"only": ["sizes", "fastpaths", "resolve"]},
           "sizes": {"1000": {"v": 3}},
           "fastpaths": {"intervals": 200, "variants": {"default": {"v": 4}, "heap-default": {"v": 5}}},
           "resolve": {"v": "new"}, "solve_exponent_cpu": None, "machine": "m2"}
    sec = merge([_write(tmp_path / "a.json", old), _write(tmp_path / "b.json", new)])
    assert sec["sizes"] == {"100": {"v": 1}, "1000": {"v": 3}}
    assert sec["fastpaths"]["variants"] == {"default": {"v": 4}, "structured": {"v": 2}, "heap-default": {"v": 5}}
    assert sec["resolve"] == {"v": "new"}           # a whole section: the later file's
    assert sec["solve_exponent_cpu"] == 1.05         # the one-size run fitted none
    assert sec["machine"] == "m1"                    # not a section: the first file's
    assert [p["started"] for p in sec["merged_from"]] == ["a", "b"]


def test_fastpaths_at_another_size_replace_the_section(tmp_path):
    old = {"started": "a", "settings": {"only": ["fastpaths"]},
           "fastpaths": {"intervals": 100, "variants": {"default": {"v": 1}}}}
    new = {"started": "b", "settings": {"only": ["fastpaths"]},
           "fastpaths": {"intervals": 200, "variants": {"lbfgs": {"v": 2}}}}
    sec = merge([_write(tmp_path / "a.json", old), _write(tmp_path / "b.json", new)])
    assert sec["fastpaths"] == new["fastpaths"]


def test_baselines_at_the_same_size_merge_per_baseline(tmp_path):
    old = {"started": "a", "settings": {"only": ["baselines"]},
           "baselines": {"intervals": 300, "antig": {"v": 1}, "opti": {"v": 2}}}
    new = {"started": "b", "settings": {"only": ["baselines"]},
           "baselines": {"intervals": 300, "antig": {"v": 3}, "scipy": {"v": 4}}}
    other = {"started": "c", "settings": {"only": ["baselines"]},
             "baselines": {"intervals": 100, "antig": {"v": 5}, "scipy": {"v": 6}}}
    sec = merge([_write(tmp_path / "a.json", old), _write(tmp_path / "b.json", new)])
    assert sec["baselines"] == {"intervals": 300, "antig": {"v": 3}, "opti": {"v": 2}, "scipy": {"v": 4}}
    sec = merge([_write(tmp_path / "a.json", old), _write(tmp_path / "c.json", other)])
    assert sec["baselines"] == other["baselines"]  # another size: the later file's section
