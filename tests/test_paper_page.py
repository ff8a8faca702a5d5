"""The paper page (granbrown study paper, docs/paper.md): made at low statistics (--small), with all
eight figure sections, and made again from the kept runs without simulating anything."""
import re

import pytest

import granbrown.api
from granbrown import studies
from granbrown.studies import paper

FIGURES = range(1, 9)


def _args(root):
    return studies.parser_for("paper").parse_args(
        ["--out", str(root / "docs"), "--runs", str(root / "runs"), "--store", str(root / "store"), "--small"])


def _sections(text):
    """'## Fig. N: ...' → the section's text (up to the next '## ')."""
    parts = re.split(r"^## ", text, flags=re.M)
    return {int(m.group(1)): part for part in parts if (m := re.match(r"Fig\. (\d+):", part))}


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    root = tmp_path_factory.mktemp("paper")
    page = paper.run(_args(root))
    return root, page, page.read_text()


def test_defaults_are_the_pages():
    args = studies.parser_for("paper").parse_args([])
    assert (args.out, args.runs, args.store, args.small) == ("docs", "runs/paper", "runs/store", False)


def test_small_page_has_every_figure(made):
    root, page, text = made
    assert page == root / "docs" / "paper.md"
    head = text.splitlines()[:5]
    assert "`granbrown study paper --out docs/ --small" in head[4]        # the command at the top
    assert head[2].startswith("Made from commit ")                      # and the commit it was made from
    sections = _sections(text)
    assert sorted(sections) == list(FIGURES)
    for n, body in sections.items():
        assert f"![Paper Fig. {n}](paper_fig{n}.png)" in body
        assert (root / "docs" / f"paper_fig{n}.png").stat().st_size > 10_000
        assert re.search(r"\*\*Command:\*\* `granbrown run fig\d ", body), n
        assert re.search(r"\*\*Wall time here:\*\* [0-9.]+ (s|min|h)", body), n
        table = [line for line in body.splitlines() if line.startswith("|")]
        assert len(table) >= 3 and table[1].startswith("|---"), n           # header, rule, rows
        assert "(σ)" in table[0], n
    assert "store" in sections[8] and "not simulated again" in sections[8]          # fig8 reuses fig7's runs
    assert "What the project finds" in sections[6]
    beyond = text.split("## Beyond the paper", 1)[1]
    for alpha in ("0.9", "0.8"):                    # docs/many_tracers.csv has both α
        for n in (7, 8):
            assert f"![Fig. {n} at 10⁵ trajectories, α = {alpha}](paper_fig{n}_many_tracers_alpha{alpha.replace('.', '')}.png)" in beyond
        assert f"α = {alpha}, measured ε = " in beyond
    assert "Not run yet" not in beyond
    hard = text.split("## Figs. 1 and 4 checked by exact hard spheres", 1)[1].split("\n## ", 1)[0]
    assert "![Figs. 1 and 4 checked by exact hard spheres](paper_fig1_fig4_hard_spheres.png)" in hard
    assert "**Command:** `granbrown run fig1-edmd " in hard and "edmd.tracers=2" in hard
    assert "(edmd, d = 3)" in hard and "compensated (edmd.compensate_tracer_cooling" in hard
    for alpha in ("0.5", "0.99"):
        assert f"α = {alpha}, measured ε = " in hard and f"α = {alpha}: X = " in hard
    assert "Largest |deviation| over the whole grid" in hard and "Hynes–Kapral–Weinberg estimate at φ = 0.01" in hard
    assert "| [1, 4 by hard spheres](#figs-1-and-4-checked-by-exact-hard-spheres) | fig1-edmd | edmd |" in text
    for name in re.findall(r"\]\((paper_fig[^)]+\.png)\)", text):
        assert (root / "docs" / name).is_file(), name


def test_second_call_reuses_the_kept_runs(made, monkeypatch):
    root, page, text = made

    def no_simulation(*args, **kwargs):
        raise AssertionError("the second call simulated a scene")

    monkeypatch.setattr(granbrown.api, "run_scene", no_simulation)
    assert paper.run(_args(root)).read_text() == text          # the same page, read from the kept runs
