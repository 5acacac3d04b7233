"""The bad-input warning throttle every node uses."""

from umlm_ros.nodes.throttle import WarningThrottle


class Logger:
    def __init__(self):
        self.lines = []

    def warning(self, text):
        self.lines.append(text)


def test_one_warning_per_kind_and_period_and_the_next_counts_the_rest():
    logger, now = Logger(), [0.0]
    warn = WarningThrottle(logger, period_s=2.0, clock=lambda: now[0])
    assert warn('joint_states', 'first')
    assert not warn('joint_states', 'second') and not warn('joint_states', 'third')
    assert warn('cmd_vel', 'another kind')  # kinds are throttled apart
    now[0] = 2.5
    assert warn('joint_states', 'fourth')
    assert logger.lines == ['first', 'another kind', 'fourth (2 similar warnings suppressed)']
