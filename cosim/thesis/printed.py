"""The thesis' printed numbers, shipped as package data (``cosim/thesis/data``, see its README.md).

* ``thesis_tables.json``: Tables V.1-V.7 as printed, with the documented OCR readings;
* ``table_V8.csv``: Table V.8 as printed;
* ``thesis_figures.json``: the numbers the text quotes for Figs. V.15-V.20.

:func:`read_table` applies the readings (lost minus signs, Table V.7's poles -90/-80 printed as
-900/-800): the one place where they are applied.
"""
import csv
import json
from pathlib import Path

__all__ = [
    "THESIS_DATA",
    "DATA_FILES",
    "missing_data",
    "printed_tables",
    "read_table",
    "printed_table_v8",
    "printed_figures",
]

#: The folder of the printed tables.
THESIS_DATA = Path(__file__).resolve().parent / "data"
DATA_FILES = ("thesis_tables.json", "table_V8.csv", "thesis_figures.json")


def missing_data():
    """The data files that are not where the package expects them (an empty list if none)."""
    return [str(THESIS_DATA / name) for name in DATA_FILES if not (THESIS_DATA / name).is_file()]


def printed_tables():
    """Tables V.1-V.7 as printed: ``{"V.1": {...}, ...}`` (see data/README.md for the fields)."""
    return json.loads((THESIS_DATA / "thesis_tables.json").read_text())


def read_table(table):
    """A table's g, sigma and poles with the documented OCR readings applied.

    Parameters
    ----------
    table : dict
        One entry of :func:`printed_tables`.

    Returns
    -------
    g : dict
        ``g11`` .. ``g22`` as read.
    sigma : list
        sigma0 .. sigma35 as read (``None`` where illegible).
    poles : list of complex
        p_d1 .. p_d6 as read.

    Examples
    --------
    >>> g, sigma, poles = read_table(printed_tables()["V.7"])
    >>> poles[2], poles[5]            # printed as -900, -800
    ((-90+0j), (-80+0j))
    """
    sigma = list(table["sigma"])
    poles = [complex(re, im) for re, im in table["poles"]]
    g = dict(table["g"])
    for note in table.get("ocr_notes", []):
        symbol, reading = note["symbol"], note["reading"]
        if symbol.startswith("sigma"):
            sigma[int(symbol[5:])] = reading
        elif symbol.startswith("p_d"):
            poles[int(symbol[3:]) - 1] = complex(*reading)
        elif symbol in g and reading is not None:
            g[symbol] = reading
    return g, sigma, poles


def printed_table_v8():
    """Table V.8 as printed: ``{(theta10, theta20, dv) [deg]: row}``, each row the CSV's strings."""
    rows = {}
    with open(THESIS_DATA / "table_V8.csv", newline="") as handle:
        for row in csv.DictReader(handle):
            rows[(int(float(row["theta10"])), int(float(row["theta20"])), int(float(row["dv"])))] = row
    return rows


def printed_figures():
    """The numbers the text quotes for Figs. V.15-V.20 (``{"fig_V15_max_stepper_angle": {...}, ...}``)."""
    return json.loads((THESIS_DATA / "thesis_figures.json").read_text())
