"""The picture of an evaluation: both trajectories from above after alignment, and the error
over time. PNG bytes, drawn with matplotlib's Agg canvas (no display, no global pyplot state).
"""

from __future__ import annotations

import io

from objnav.evaluation.metrics import TrajectoryEvaluation


def render_png(evaluation: TrajectoryEvaluation, *, dpi: int = 120) -> bytes:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    ate = evaluation.ate
    gt, est = evaluation.gt, evaluation.est
    est_aligned = ate.alignment.apply(est.positions)
    figure = Figure(figsize=(12, 5), dpi=dpi, layout="constrained")
    FigureCanvasAgg(figure)
    top, errors = figure.subplots(1, 2, width_ratios=(1, 1.3))

    top.plot(gt.positions[:, 0], gt.positions[:, 1], color="0.25", linewidth=1.2,
             label=f"ground truth ({len(gt)} poses)")
    top.plot(est_aligned[:, 0], est_aligned[:, 1], color="tab:blue", linewidth=1.0,
             label=f"estimate, {ate.alignment.method.value} aligned ({len(est)} poses)")
    top.plot(gt.positions[0, 0], gt.positions[0, 1], "o", color="0.25", markersize=4)
    top.set_aspect("equal", adjustable="datalim")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.set_title("trajectories, top view")
    top.grid(True, linewidth=0.3)
    top.legend(loc="best", fontsize=8)

    t0 = gt.stamps[0]
    stats = ate.translation_m
    errors.plot(ate.stamps - t0, ate.errors_m, color="tab:red", linewidth=1.0, zorder=3,
                label=f"ATE (RMSE {stats.rmse:.4f} m, {stats.count} pairs)")
    errors.axhline(stats.rmse, color="tab:red", linewidth=0.6, linestyle="--")
    for rpe, colour in ((evaluation.rpe_per_second, "tab:green"),
                        (evaluation.rpe_per_frame, "tab:purple")):
        if rpe is not None:
            errors.plot(rpe.stamps - t0, rpe.translation_errors_m, color=colour, linewidth=0.7,
                        alpha=0.8, label=f"RPE per {rpe.unit.value[:-1]}, {rpe.definition.value} "
                                         f"(RMSE {rpe.translation_m.rmse:.4f} m)")
    errors.set_xlabel(f"time since {t0:.3f} s [s]")
    errors.set_ylabel("translational error [m]")
    errors.set_title("error over time")
    errors.set_ylim(bottom=0)
    errors.grid(True, linewidth=0.3)
    errors.legend(loc="upper left", fontsize=8)

    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    return buffer.getvalue()
