"""What the recorder reports of a recording (no rclpy): its /diagnostics report (per topic the
messages received and their rate, WARN on write errors) and, at the end, the bag metadata's
``custom_data`` and the warnings (the topics with gaps, the messages not written)."""
from __future__ import annotations

from core_pkg.health import OK, WARN, Report
from sim_pkg.bag.steps import StepReport


def diagnostics(name: str, namespace: str, counts: dict[str, int], rates: dict[str, float],
                write_errors: int, bag: str) -> Report:
    """The recorder's report: `counts` per topic, `rates` [Hz, wall]."""
    values = [('topics', str(len(counts))), ('messages', str(sum(counts.values()))),
              ('write_errors', str(write_errors)), ('bag', bag)]
    for topic, n in counts.items():
        values += [(f'{topic}.count', str(n)), (f'{topic}.rate_hz', f'{rates[topic]:.4g}')]
    level, message = ((WARN, f'{write_errors} messages could not be written')
                      if write_errors else (OK, 'OK'))
    return Report(name, namespace, level, message, values)


def custom_data(reports: list[StepReport]) -> dict[str, str]:
    """``bag_record.received.<topic>`` and, for the topics on the step grid,
    ``bag_record.missing_steps.<topic>``."""
    out = {}
    for r in reports:
        out[f'bag_record.received.{r.topic}'] = str(r.received)
        if r.spacing:
            out[f'bag_record.missing_steps.{r.topic}'] = str(r.missing)
    return out


def warnings(reports: list[StepReport], write_errors: int) -> list[str]:
    """The closing warnings: the topics with gaps, the messages that could not be written."""
    gaps = [r for r in reports if r.missing]
    out = ['gaps in the recording: ' + ', '.join(f'{r.topic} ({r.missing} missing steps)'
                                                 for r in gaps)] if gaps else []
    return out + ([f'{write_errors} messages could not be written'] if write_errors else [])
