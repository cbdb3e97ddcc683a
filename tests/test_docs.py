"""The API reference (``make docs``): Sphinx builds it with warnings as errors, the pages
document the public names with their signatures, the docstrings' math is MathJax markup, and
MathJax comes from beside the pages (no script from the network)."""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DOCS = REPO / "docs"


def _conf():
    """``docs/conf.py`` as a module (its page helpers)."""
    spec = importlib.util.spec_from_file_location("nsm_docs_conf", DOCS / "conf.py")
    conf = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(conf)
    return conf


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """The reference built from scratch (``-E``) into a temporary folder, ``-W``."""
    tmp = tmp_path_factory.mktemp("docs")
    out = tmp / "html"
    cmd = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-E", "-q", "-b", "html"]
    cmd += ["-d", str(tmp / "doctrees"), str(DOCS), str(out)]
    run = subprocess.run(cmd, cwd=tmp, capture_output=True, text=True, timeout=900)
    assert run.returncode == 0, f"sphinx failed:\n{run.stdout}\n{run.stderr}"
    return out


@pytest.mark.slow
def test_the_reference_documents_compute_bounds(site) -> None:
    page = (site / "bounds.html").read_text(encoding="utf-8")
    assert 'id="nsmlib.bounds.compute_bounds"' in page
    signature = page.split('id="nsmlib.bounds.compute_bounds"', 1)[1].split("</dt>", 1)[0]
    text = re.sub(r"<[^>]+>", "", signature)
    for part in ("compute_bounds", "network", "lower", "upper", "method", "cache", "options"):
        assert part in text
    assert "NetworkBounds" in text  # the return annotation
    assert 'id="nsmlib.bounds.crown.crown_bounds"' in page  # a submodule's own section
    result = (site / "problem.html").read_text(encoding="utf-8")
    assert 'id="nsmlib.result.InversionResult"' in result
    assert '<span class="pre">~' not in result  # annotations without a stray short-name mark
    # a class the package defines, though its submodules import it
    assert 'id="nsmlib.physics.Simulator"' in (site / "physics.html").read_text(encoding="utf-8")


@pytest.mark.slow
def test_a_reexported_name_links_to_where_it_is_defined(site) -> None:
    # nsmlib's docstring says :class:`NetworkDefinition` (re-exported from nsmlib.network)
    index = (site / "index.html").read_text(encoding="utf-8")
    assert 'href="network.html#nsmlib.network.NetworkDefinition"' in index


@pytest.mark.slow
def test_the_docstrings_math_is_mathjax_markup(site) -> None:
    page = (site / "bounds.html").read_text(encoding="utf-8")
    # nsmlib.bounds.crown: an inline :math: and a .. math:: block
    assert re.search(r'<span class="math notranslate nohighlight">\\\(.*?\\\)</span>', page)
    assert '<div class="math notranslate nohighlight">' in page and r"\min_{x \in" in page
    assert 'src="_static/mathjax/MathJax.js' in page
    assert "TeX-AMS-MML_HTMLorMML-full.js" in page


@pytest.mark.slow
def test_the_pages_need_no_network(site) -> None:
    mathjax = site / "_static" / "mathjax"
    for name in ("MathJax.js", "config/TeX-AMS-MML_HTMLorMML-full.js", "config/Safe.js"):
        assert (mathjax / name).is_file(), name
    assert (mathjax / "fonts" / "HTML-CSS" / "STIX-Web").is_dir()
    pages = sorted(site.glob("*.html"))
    assert len(pages) > 20
    remote = re.compile(r"<(script|link|img)\b[^>]*\b(src|href)=[\"'](https?:)?//", re.I)
    for page in pages:
        assert not remote.search(page.read_text(encoding="utf-8")), page.name


def test_a_page_lists_the_package_tree() -> None:
    rst = "\n".join(_conf().module_rst("nsmlib.bounds"))
    for sub in ("base", "crown", "interval", "lp", "milp", "cache"):
        assert f".. automodule:: nsmlib.bounds.{sub}\n   :members:" in rst
    # the package shows its own names; a re-export is documented once, where it is defined
    package = rst.split("\n")[1]
    assert package.startswith("   :members:") and "compute_bounds" in package
    assert "interval_bounds" not in package and "NetworkBounds" not in package


def test_a_module_not_there_is_left_out_and_a_broken_one_fails(tmp_path, monkeypatch) -> None:
    conf = _conf()
    assert conf.module_rst("nsmlib.no_such_module") == []
    (tmp_path / "nsm_docs_broken").mkdir()
    (tmp_path / "nsm_docs_broken" / "__init__.py").write_text('"""A package."""\n')
    (tmp_path / "nsm_docs_broken" / "bad.py").write_text("raise RuntimeError('boom')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(RuntimeError, match="boom"):
        conf.module_rst("nsm_docs_broken")
    monkeypatch.delitem(sys.modules, "nsm_docs_broken", raising=False)
