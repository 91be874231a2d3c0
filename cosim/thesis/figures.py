"""Figures in the layout of Chapter V: (a) linear model response, (b) nonlinear model response,
(c) the error between them, (d) the joint torques with the 4.3 N.m limit. Degrees on the axes."""
import math

import numpy as np

__all__ = ["four_panel_figure", "trajectory_figure", "coupling_error_figure", "digital_error_figure", "map_figure",
           "payload_figure", "reduced_order_figure", "slip_margin_figure"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")  # files only, no display
    import matplotlib.pyplot as plt

    return plt


#: A time series is drawn through at most this many bins of its samples (:func:`_envelope`).
ENVELOPE_BINS = 1000


def _envelope(time, values, bins=ENVELOPE_BINS):
    """The samples of ``values`` (over increasing ``time``) that draw the same line at screen resolution.

    Splits the samples into ``bins`` runs of consecutive indices and keeps, of each, the first, the last,
    the smallest and the largest (in order): every extreme and every jump of the full series is drawn,
    through at most ``4 bins`` points instead of all of them (a 15 s run at 1 ms has 15001; a panel is
    some 450 pixels wide). Shorter series are returned as they are.
    """
    time = np.asarray(time)
    values = np.asarray(values)
    count = len(values)
    if count <= 4 * bins:
        return time, values
    width = -(-count // bins)
    rows = -(-count // width)
    padded = np.concatenate([values, np.full(rows * width - count, values[-1])]).reshape(rows, width)
    starts = np.arange(rows) * width
    keep = np.concatenate([starts, np.minimum(starts + width - 1, count - 1),
                           starts + np.argmin(padded, axis=1), starts + np.argmax(padded, axis=1)])
    keep = np.unique(np.minimum(keep, count - 1))
    return time[keep], values[keep]


def _four_panels(plt):
    """A 2 x 2 figure of Chapter V's layout, 11 x 7.5 in, with fixed margins: room for the suptitle,
    the panel titles and the tick labels, which are kept short (a power of ten above the axis for
    values below 1e-3 or from 1e4 on). A layout engine measures every tick label of every panel and
    draws twice, more than half of such a figure's time, for the same result here."""
    figure, axes = plt.subplots(2, 2, figsize=(11, 7.5))
    figure.subplots_adjust(left=0.075, right=0.985, bottom=0.07, top=0.915, wspace=0.2, hspace=0.3)
    for axis in axes.ravel():
        axis.ticklabel_format(axis="y", style="sci", scilimits=(-3, 4))
    return figure, axes


def _plot_series(axis, time, values, *args, **kwargs):
    """``axis.plot`` of a time series through its :func:`_envelope`."""
    return axis.plot(*_envelope(time, values), *args, **kwargs)


def _save(plt, figure, path):
    """Write the figure to ``path`` (PNG, 90 dpi) and close it."""
    figure.savefig(path, dpi=90)
    plt.close(figure)
    return path


def _save_log_plot(plt, figure, axis, path, xlabel, ylabel, title):
    """Label, grid and legend of a log-log error plot, then :func:`_save`."""
    axis.set_xlabel(xlabel)
    axis.set_ylabel(ylabel)
    axis.set_title(title)
    axis.grid(True, which="both", alpha=0.3)
    axis.legend(fontsize=8)
    return _save(plt, figure, path)


def four_panel_figure(linear, nonlinear, path, title, tau_max=4.3, command=None, labels=("linear", "nonlinear")):
    """Write a Figure V.1-style PNG.

    Parameters
    ----------
    linear, nonlinear : numpy structured arrays
        With fields time [s], theta1, theta2 [rad], tau1, tau2 [N.m], sampled at the same times.
    path : path-like
        The PNG to write.
    title : str
    tau_max : float
        The torque limit drawn in panel (d) [N.m].
    command : numpy.ndarray, optional
        (times, v1, v2) in s and rad, drawn dashed in (a) and (b).
    """
    plt = _pyplot()
    figure, axes = _four_panels(plt)
    for axis, result, name in ((axes[0, 0], linear, "(a) " + labels[0]), (axes[0, 1], nonlinear, "(b) " + labels[1])):
        _plot_series(axis, result["time"], np.degrees(result["theta1"]), label="theta1")
        _plot_series(axis, result["time"], np.degrees(result["theta2"]), label="theta2")
        if command is not None:
            _plot_series(axis, command[0], np.degrees(command[1]), "k--", linewidth=0.8, label="v1")
            _plot_series(axis, command[0], np.degrees(command[2]), "k:", linewidth=0.8, label="v2")
        axis.set_title(f"{name} response")
        axis.set_ylabel("joint angle [deg]")
        axis.legend(loc="best", fontsize=8)
    error = axes[1, 0]
    count = min(len(linear), len(nonlinear))
    for joint in ("theta1", "theta2"):
        difference = np.degrees(nonlinear[joint][:count] - linear[joint][:count])
        _plot_series(error, linear["time"][:count], difference, label=f"{joint}: {labels[1]} - {labels[0]}")
    error.set_title("(c) error between the responses")
    error.set_ylabel("error [deg]")
    error.legend(loc="best", fontsize=8)
    torque = axes[1, 1]
    _plot_series(torque, nonlinear["time"], nonlinear["tau1"], label="tau1")
    _plot_series(torque, nonlinear["time"], nonlinear["tau2"], label="tau2")
    for sign in (1, -1):
        torque.axhline(sign * tau_max, color="r", linestyle="--", linewidth=0.8)
    torque.set_title(f"(d) {labels[1]} joint torques (limit {tau_max:g} N.m)")
    torque.set_ylabel("torque [N.m]")
    torque.legend(loc="best", fontsize=8)
    for axis in axes.ravel():
        axis.set_xlabel("time [s]")
        axis.grid(True, alpha=0.3)
    figure.suptitle(title)
    return _save(plt, figure, path)


def trajectory_figure(nonlinear, linear, command_xy, path, title, tau_max=4.3):
    """Figures V.16-V.17: (a) commands, (b) end-effector path and error, (c), (d) torques."""
    plt = _pyplot()
    figure, axes = _four_panels(plt)
    axis = axes[0, 0]
    for joint in ("1", "2"):
        command = nonlinear["v" + joint] if "v" + joint in nonlinear.dtype.names else nonlinear["theta" + joint]
        _plot_series(axis, nonlinear["time"], np.degrees(command), label=f"v{joint} / theta{joint}")
    axis.set_title("(a) command applied to each joint")
    axis.set_ylabel("angle [deg]")
    axis.set_xlabel("time [s]")
    axis.legend(fontsize=8)
    path_axis = axes[0, 1]
    path_axis.plot(command_xy[0] * 100, command_xy[1] * 100, "k--", linewidth=0.8, label="desired line")
    path_axis.plot(nonlinear["x_tip"] * 100, nonlinear["y_tip"] * 100, label="nonlinear")
    if linear is not None:
        path_axis.plot(linear["x_tip"] * 100, linear["y_tip"] * 100, label="linear", alpha=0.7)
    path_axis.set_title("(b) end-effector trajectory")
    path_axis.set_xlabel("x [cm]")
    path_axis.set_ylabel("y [cm]")
    path_axis.legend(fontsize=8)
    for axis, joint in ((axes[1, 0], "tau1"), (axes[1, 1], "tau2")):
        _plot_series(axis, nonlinear["time"], nonlinear[joint])
        for sign in (1, -1):
            axis.axhline(sign * tau_max, color="r", linestyle="--", linewidth=0.8)
        axis.set_title(f"({'c' if joint == 'tau1' else 'd'}) torque applied to link {joint[-1]}")
        axis.set_ylabel("torque [N.m]")
        axis.set_xlabel("time [s]")
    for axis in axes.ravel():
        axis.grid(True, alpha=0.3)
    figure.suptitle(title)
    return _save(plt, figure, path)


def coupling_error_figure(rows, path, title):
    """Max deviation from the monolithic loop [deg] against the communication step, per scheme.

    ``rows`` is a list of (scheme name, step [s], error [deg] or NaN for divergence).
    """
    plt = _pyplot()
    figure, axis = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    for scheme in dict.fromkeys(row[0] for row in rows):
        points = [(h, e) for name, h, e in rows if name == scheme]
        steps = [h * 1e3 for h, e in points if math.isfinite(e)]
        errors = [e for h, e in points if math.isfinite(e)]
        axis.loglog(steps, errors, "o-", label=scheme)
    return _save_log_plot(plt, figure, axis, path, "communication step [ms]",
                          "max deviation from the monolithic loop [deg]", title)


def digital_error_figure(rows, path, title, step_deg=10.0):
    """Deviation from the continuous design [deg] against the sample period, per method and plant.

    ``rows`` are the dicts of :func:`cosim.thesis.reproduce.digital_study`; diverging runs are left out.
    """
    plt = _pyplot()
    figure, axis = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    for method in dict.fromkeys(r["method"] for r in rows):
        for plant, style in (("linear", "o-"), ("nonlinear", "s--")):
            points = sorted((r["T"], r["deviation_deg"]) for r in rows
                            if r["method"] == method and r["plant"] == plant and r["step_deg"] == step_deg
                            and math.isfinite(r["deviation_deg"]))
            if points:
                axis.loglog([T * 1e3 for T, _ in points], [e for _, e in points], style, label=f"{method}, {plant} arm")
    axis.axhline(0.1, color="k", linestyle=":", linewidth=0.8, label="0.1 deg")
    return _save_log_plot(plt, figure, axis, path, "sample period T [ms]",
                          "max deviation from the continuous design [deg]", title)


def map_figure(grid, theta2, steps, path, title):
    """A map of one Table V.8 column over theta20 [deg] (x) and the step [deg] (y); NaN left blank."""
    plt = _pyplot()
    figure, axis = plt.subplots(figsize=(7.5, 4.5), constrained_layout=True)
    image = axis.pcolormesh(theta2, steps, np.ma.masked_invalid(grid), shading="nearest", cmap="viridis")
    figure.colorbar(image, ax=axis, label=title)
    axis.set_xlabel("theta20 [deg]")
    axis.set_ylabel("step of both joints [deg]")
    axis.set_title(title)
    return _save(plt, figure, path)


def payload_figure(rows, path, field, label):
    """One Table V.8 column against the payload [kg], a line per theta20."""
    plt = _pyplot()
    figure, axis = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    for angle in sorted({row["theta2"] for row in rows}):
        points = sorted((row["payload"], float(row[field])) for row in rows if row["theta2"] == angle)
        axis.plot([p for p, _ in points], [v for _, v in points], "o-", label=f"theta20 = {angle:g} deg")
    axis.set_xlabel("payload at the tip [kg]")
    axis.set_ylabel(label)
    axis.grid(True, alpha=0.3)
    axis.legend(fontsize=8)
    return _save(plt, figure, path)


def reduced_order_figure(panels, path):
    """The 10 deg step of the sixth-order loop, its fourth-order approximation and the nonlinear arm.

    Parameters
    ----------
    panels : list of dict
        One per pair of real poles: ``title``; ``time`` [s]; ``sixth``, ``fourth``, ``nonlinear``
        arrays of shape (N, 2) of joint-angle changes [rad] (``nonlinear`` may be None).
    path : path-like
        The PNG to write: the responses; the sixth-order loop minus the fourth-order model (the
        linear arm); the nonlinear arm minus the fourth-order model -- all in deg.
    """
    plt = _pyplot()
    figure, axes = plt.subplots(3, len(panels), figsize=(4.6 * len(panels), 9.5), constrained_layout=True,
                                squeeze=False)
    for column, panel in enumerate(panels):
        top, middle, bottom = axes[0, column], axes[1, column], axes[2, column]
        for joint, color in ((0, "C0"), (1, "C1")):
            _plot_series(top, panel["time"], np.degrees(panel["sixth"][:, joint]), color=color, label=f"theta{joint + 1}, 6th order")
            _plot_series(top, panel["time"], np.degrees(panel["fourth"][:, joint]), color=color, linestyle="--",
                         label=f"theta{joint + 1}, 4th order")
            _plot_series(middle, panel["time"], np.degrees(panel["sixth"][:, joint] - panel["fourth"][:, joint]), color=color,
                         label=f"theta{joint + 1}")
            if panel["nonlinear"] is not None:
                _plot_series(bottom, panel["time"], np.degrees(panel["nonlinear"][:, joint] - panel["fourth"][:, joint]),
                             color=color, label=f"theta{joint + 1}")
        top.set_title(f"{panel['title']}: 10 deg step")
        top.set_ylabel("joint angle change [deg]")
        middle.set_title("linear arm: 6th-order loop - 4th-order model")
        middle.set_ylabel("deviation [deg]")
        bottom.set_title("nonlinear arm (co-simulation) - 4th-order model")
        bottom.set_ylabel("deviation [deg]")
        bottom.set_xlabel("time [s]")
        for axis in (top, middle, bottom):
            axis.legend(loc="best", fontsize=7)
    return _save(plt, figure, path)


def slip_margin_figure(curves, path, limit_deg=45.0):
    """The largest stepper torque angle against the ramp duration, one line per Table V.8 row.

    Parameters
    ----------
    curves : list of (str, sequence of float, sequence of float)
        Label, ramp durations [s] (0: the step) and the largest torque angle [deg(el)] of each run.
    path : path-like
    limit_deg : float
        The end of the linear range (Fig. II.2) [deg(el)], drawn as a line.
    """
    plt = _pyplot()
    figure, axis = plt.subplots(figsize=(8.5, 5.5), constrained_layout=True)
    for label, durations, angles in curves:
        order = np.argsort(durations)
        axis.plot(np.asarray(durations)[order], np.asarray(angles)[order], marker="o", markersize=3, linewidth=1.0,
                  label=label)
    axis.axhline(limit_deg, color="r", linestyle="--", linewidth=1.0, label=f"slip limit {limit_deg:g} deg(el)")
    axis.set_yscale("log")
    axis.set_xlabel("ramp duration to the same step [s] (0: the step)")
    axis.set_ylabel("largest stepper torque angle [deg(el)]")
    axis.set_title("Slip margin against the ramp duration (rows of Table V.8 that slip)")
    axis.legend(loc="upper right", fontsize=7, ncol=2)
    return _save(plt, figure, path)
