"""Plain verdicts on the command line: whether an operating point is usable, figures that name the device and
mark pull-in, labels computed for the device, the report's one line for another device, one progress line."""

from __future__ import annotations

import io
import json
import logging

import numpy as np
import pytest

from dynamics import GyroscopeModel
from dynamics.averaging.regions import classify_region
from dynamics.cli import main
from dynamics.cli.averaging import _labelled_points
from dynamics.cli.output import ProgressLine


@pytest.mark.parametrize("vd, va, verdict", [("10", "10", "operating point usable: region A"),
                                             ("30", "30", "operating point not usable: region C")])
def test_region_and_response_say_whether_the_point_is_usable(vd, va, verdict, capsys):
    assert main(["region", "--vd", vd, "--va", va]) == 0
    assert capsys.readouterr().out.splitlines()[0].startswith(verdict)
    assert main(["response", "--vd", vd, "--va", va, "--no-multistart"]) == 0
    assert capsys.readouterr().out.splitlines()[0].startswith(verdict)
    assert main(["region", "--vd", vd, "--va", va, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["usable"] is ("not" not in verdict)


@pytest.mark.slow
def test_sweep_says_whether_the_point_is_usable_and_that_it_pulled_in(capsys, tmp_path):
    """(40, 40) V is region D: the up-sweep through the resonance pulls in; the verdict and the figure say so."""
    plot = tmp_path / "sweep.png"
    assert main(["sweep", "--vd", "40", "--va", "40", "--omega-from", "0.95", "--omega-to", "1.1", "--points", "40",
                 "--json", "--plot", str(plot)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["region_verdict"]["usable"] is False and out["region_verdict"]["region"] == "D"
    assert out["pulled_in"] and "this sweep pulled in at Omega" in out["region_verdict"]["verdict"]
    assert plot.is_file()


@pytest.mark.slow
def test_the_transition_sets_plot_labels_what_the_device_gives():
    """Labels are the device's regions (the engine's, checked here against the continuation) at points spread
    over the requested range (here 3-30 V for the paper's device, whose Fig. 14 points are not among them),
    never a copied list."""
    model = GyroscopeModel()
    pts = _labelled_points(model, 3.0, 30.0, "taylor")
    assert all(3.0 < vd == va < 30.0 for vd, va, _ in pts)
    assert not {(vd, va) for vd, va, _ in pts} & {(10.0, 10.0), (30.0, 10.0), (30.0, 30.0), (40.0, 40.0)}
    for vd, va, label in pts:
        assert label == classify_region(model.with_operating_point(vd_V=vd, va_V=va)).region
    assert len({label for *_, label in pts}) >= 2


def test_report_on_another_device_says_so_in_one_line_pointing_to_the_datasheet(capsys, tmp_path):
    code = main(["report", "--device", "soi50", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1
    assert "for device 'zhang2022' only" in err and "python -m dynamics datasheet --device soi50" in err


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_is_one_line_rewritten_in_place_on_a_terminal():
    stream = _Terminal()
    handler = ProgressLine(stream)
    log = logging.getLogger("test.progress.line")
    log.addHandler(handler)
    log.setLevel(logging.INFO)
    log.propagate = False
    try:
        for k in range(5):
            log.info("step %d", k)
        log.warning("a warning")
    finally:
        log.removeHandler(handler)
        handler.close()
    text = stream.getvalue()
    assert text.count("\n") == 2 and text.count("\r") == 5      # five steps on one line; the warning on its own
    assert text.endswith("warning: " + text.split("warning: ")[1]) and "step 4" in text


def test_progress_off_a_terminal_writes_a_line_at_most_every_interval():
    stream = io.StringIO()
    handler = ProgressLine(stream, min_interval_s=3600.0)
    record = logging.LogRecord("x", logging.INFO, __file__, 1, "step", None, None)
    for _ in range(10):
        handler.emit(record)
    assert stream.getvalue() == ""
    handler.min_interval_s = 0.0
    handler.emit(record)
    assert stream.getvalue().count("\n") == 1
    assert np.isfinite(handler.t0)
