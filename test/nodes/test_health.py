"""InputHealth: what every node reports of its inputs on /diagnostics."""

import threading

from diagnostic_msgs.msg import DiagnosticStatus

from umlm_ros.nodes.health import InputHealth, status


def test_counts_rates_over_the_period_and_the_last_error():
    now = [10.0]
    health = InputHealth(['joint_states', 'odom'], clock=lambda: now[0])
    assert health.values() == {
        'received_joint_states': '0', 'rate_joint_states_Hz': '0.00', 'dropped_joint_states': '0',
        'received_odom': '0', 'rate_odom_Hz': '0.00', 'dropped_odom': '0', 'last_error': 'none'}
    for _ in range(50):
        health.received('joint_states')
    health.dropped('joint_states', 'joint_states lacks theta1')
    now[0] += 2.0
    values = health.values()
    assert values['received_joint_states'] == '50' and values['dropped_joint_states'] == '1'
    assert values['rate_joint_states_Hz'] == '25.00'  # 50 in the 2 s since the last call
    assert values['last_error'] == 'joint_states: joint_states lacks theta1'
    # A status published on an event repeats the period's rates; the next period counts anew.
    health.received('joint_states')
    now[0] += 0.1
    assert health.values(advance=False)['rate_joint_states_Hz'] == '25.00'
    now[0] += 0.9
    assert health.values()['rate_joint_states_Hz'] == '1.00'
    health.error('request refused: release is possible in HOLD only')
    assert health.values()['last_error'] == 'request refused: release is possible in HOLD only'
    assert health.count('joint_states') == (51, 1)


def test_a_topic_counted_later_is_reported_too_and_counting_is_thread_safe():
    health = InputHealth([])
    threads = [threading.Thread(target=lambda: [health.received('cmd_vel') for _ in range(10000)])
               for _ in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert health.count('cmd_vel') == (40000, 0)
    assert health.values()['received_cmd_vel'] == '40000'


def test_status_is_the_suites():
    made = status(DiagnosticStatus.WARN, 'x: y', 'paused', {'a': '1'})
    assert made.hardware_id == 'umlm' and made.level == DiagnosticStatus.WARN
    assert [(item.key, item.value) for item in made.values] == [('a', '1')]
