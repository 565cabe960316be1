"""sphinx-gallery helper: collect the matplotlib Figures an example holds.

penrisk's plotting functions build :class:`matplotlib.figure.Figure` objects on the Agg
canvas without pyplot (:mod:`penrisk.plotting.figures`), so sphinx-gallery's matplotlib
scraper, which asks pyplot for its figures, does not see them.  This scraper looks for
Figures among the example's global variables after each code block and writes every one it
has not written before.
"""

from __future__ import annotations

from pathlib import PurePosixPath

_SEEN = "_penrisk_seen_figures"


def figure_scraper(block, block_vars, gallery_conf, **kwargs):
    from matplotlib.figure import Figure
    from sphinx_gallery.scrapers import figure_rst

    seen = block_vars.setdefault(_SEEN, [])
    figures = [v for v in block_vars["example_globals"].values()
               if isinstance(v, Figure) and not any(v is s for s in seen)]
    if not figures:
        return ""
    paths = []
    for fig, image_path in zip(figures, block_vars["image_path_iterator"]):
        image_path = PurePosixPath(image_path)
        fig.savefig(str(image_path), dpi=90)
        seen.append(fig)
        paths.append(image_path)
    return figure_rst(paths, gallery_conf["src_dir"])
