"""The soak's count check: what a complete default bag holds."""
import json
import math

from i2c_ros.analysis.scan import Scan
from i2c_ros.reliability.soak import expected_counts, plans_every, received_commands
from i2c_ros.wire import names

PUBLISHED = {'state': 1000, 'command': 990, 'command_covariance': 990, 'plan': 101}


def test_one_plan_in_every_and_every_command_published():
    expected = expected_counts(PUBLISHED, {}, 10)
    assert expected == {'state': 1000, 'command': 990, 'command_covariance': 990, 'plan': 11}
    assert expected_counts(PUBLISHED, {}, 1)['plan'] == 101
    assert expected_counts({**PUBLISHED, 'plan': None}, {}, 10)['plan'] is None


def test_the_commands_the_plants_reader_took_are_accepted_and_rejected_ones():
    assert received_commands({names.ACCEPTED_COMMANDS: 985, names.REJECTED_COMMANDS: 2}) == 987
    assert received_commands({names.ACCEPTED_COMMANDS: 985}) is None


def test_the_decimation_is_read_from_the_bags_parameter_record():
    def scan(record):
        return Scan('bag', None, False, {}, metadata={names.SIMULATOR_PARAMETERS: record})

    assert plans_every(scan({names.RECORD_PLANS_EVERY: json.dumps(10)})) == 10
    assert plans_every(scan({})) == 1  # a bag of before: every plan
    assert plans_every(scan({names.RECORD_PLANS_EVERY: 'garbled'})) == 1
    assert math.ceil(101 / plans_every(scan({names.RECORD_PLANS_EVERY: '4'}))) == 26
