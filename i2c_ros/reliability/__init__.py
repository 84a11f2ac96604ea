"""The reliability harness: soak, process faults, two hosts over a lossy link, fuzzed inputs.

``i2c-ros reliability PART`` (:mod:`i2c_ros.reliability.command`) runs one part or all of
them, bounded in time, with progress on stderr; each part writes its figures as JSON next
to ``docs/results/reliability.md`` and the Markdown file is rebuilt from every part's JSON
(:mod:`~i2c_ros.reliability.report`). Parts: :mod:`~i2c_ros.reliability.soak`,
:mod:`~i2c_ros.reliability.faults`, :mod:`~i2c_ros.reliability.twohosts`,
:mod:`~i2c_ros.reliability.fuzz`. The nodes run as processes
(:mod:`~i2c_ros.reliability.loop`); everything is read back from their MCAP bags
(:mod:`i2c_ros.analysis.scan`, figures in :mod:`~i2c_ros.reliability.bagscan`) and logs.
No ROS imports in this package: the one ROS piece, the fuzzing publisher, is
:mod:`i2c_ros.ros.fuzz_publisher`, run as a process.
"""
