"""Load a figure from a built-in name or a file (URDF, BVH, or nlpik's own TOML), and save one."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from nlpik.errors import FigureError, FileFormatError, choices, did_you_mean
from nlpik.figure.figure import Figure
from nlpik.figure.mimic import with_free_mimic_joints

FILE_FORMATS = {".urdf": "URDF", ".xml": "MJCF", ".bvh": "BVH", ".toml": "nlpik TOML"}


def sample_path(name: str) -> Path:
    """Path of a sample file shipped in ``nlpik/data`` (``panda.urdf``, ``walk.bvh``, ...)."""
    path = Path(str(resources.files("nlpik") / "data" / name))
    if not path.exists():
        shipped = sorted(p.name for p in path.parent.iterdir()) if path.parent.exists() else []
        raise FileFormatError(f"no sample file {name!r}; shipped samples: {choices(shipped)}")
    return path


#: Keyword options a figure file takes, by format (built-ins take their builder's parameters).
FILE_OPTIONS: dict[str, tuple[str, ...]] = {
    ".urdf": ("floating_base", "mimic", "massless", "all_links"),
    ".xml": ("floating_base",),
    ".bvh": (),
    ".toml": ("floating_base", "mimic"),
}


def load_figure(spec: str | Path, **params) -> Figure:
    """A figure from a built-in name (``chain-30``, ``humanoid``...) or a
    ``.urdf``/``.xml`` (MJCF)/``.bvh``/``.toml`` path.

    ``params`` go to the built-in builder; ``floating_base=True`` puts a built-in, URDF or TOML
    figure on a free root (:func:`~nlpik.figure.floating.with_floating_base`), and ``mimic=False``
    keeps a URDF's or TOML figure's mimic joints free; ``all_links=True`` makes every link of a
    URDF a site (default: its root, leaf and frame links).  A BVH root already carries its own
    position and rotation channels, so a BVH file takes no options.  For a BVH file only the
    figure is returned; use :func:`nlpik.figure.bvh.load_bvh` for the motion frames too.
    """
    path = Path(spec)
    suffix = path.suffix.lower()
    if suffix in FILE_FORMATS:
        valid = FILE_OPTIONS[suffix]
        for key in params:
            if key not in valid:
                raise FigureError(
                    f"{path}: a {FILE_FORMATS[suffix]} file takes no option {key!r}"
                    f"{did_you_mean(key, valid)}; valid: {choices(valid)}"
                    + (
                        "; a BVH root carries its own position and rotation channels"
                        if suffix == ".bvh" and key == "floating_base"
                        else ""
                    )
                )
            if not isinstance(params[key], bool):
                raise FigureError(
                    f"{path}: option {key} must be true or false; got {params[key]!r}"
                )
        if not path.exists():
            raise FileFormatError(f"{path}: no such {FILE_FORMATS[suffix]} file")
        if suffix == ".urdf":
            from nlpik.figure.urdf import load_urdf

            return load_urdf(path, **params)
        if suffix == ".xml":
            from nlpik.figure.mjcf import load_mjcf

            return load_mjcf(path, **params)
        if suffix == ".bvh":
            from nlpik.figure.bvh import load_bvh

            return load_bvh(path).figure
        from nlpik.figure.toml_format import load_figure_toml

        figure = load_figure_toml(path)
        if params.get("mimic") is False:
            figure = with_free_mimic_joints(figure)
        if params.get("floating_base"):
            from nlpik.figure.floating import with_floating_base

            try:
                figure = with_floating_base(figure)
            except FigureError as exc:
                raise FileFormatError(f"{path}: {exc}") from None
        return figure
    if suffix:
        raise FileFormatError(
            f"{path}: unknown figure file type {suffix!r}; valid: {', '.join(FILE_FORMATS)}"
        )
    from nlpik.figure.builtin import builtin_figure

    return builtin_figure(str(spec), **params)


def save_figure(figure: Figure, path: str | Path) -> Path:
    """Write ``figure`` to nlpik's TOML format (the only writable format)."""
    path = Path(path)
    if path.suffix.lower() != ".toml":
        raise FigureError(f"{path}: figures are saved as .toml; got {path.suffix!r}")
    from nlpik.figure.toml_format import save_figure_toml

    save_figure_toml(figure, path)
    return path
