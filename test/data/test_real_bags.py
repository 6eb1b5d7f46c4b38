# Copyright 2026 fuzzy_yaw_ros maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Bags written by the real rosbag2 (test/real_bags, see its README).

None carries detections or poses: `info` must list each one, and `extract`
must end in one 'required topic missing' line that lists what the bag has,
never a parser error about an unrelated topic.
"""

from bagkit import REAL_BAGS
from fuzzy_yaw_ros.cli import main
from fuzzy_yaw_ros.data.bag import deserializer_for, iter_raw_messages

# bag folder -> {topic: (type, message count)}
EXPECTED = {
    'mcap_cdr_test': {'/array_topic': ('test_msgs/msg/Arrays', 4),
                      '/test_topic': ('test_msgs/msg/BasicTypes', 3)},
    'sqlite3_cdr_test': {'/array_topic': ('test_msgs/msg/Arrays', 4),
                         '/test_topic': ('test_msgs/msg/BasicTypes', 3)},
    'mcap_topics_and_service_events': {
        '/events/write_split': ('rosbag2_interfaces/msg/WriteSplitEvent', 0),
        '/test_service1/_service_event': ('test_msgs/srv/BasicTypes_Event', 4),
        '/test_service2/_service_event': ('test_msgs/srv/BasicTypes_Event', 4),
        '/test_topic1': ('test_msgs/msg/Strings', 1),
        '/test_topic2': ('test_msgs/msg/Strings', 1)},
    'sqlite3_multiple_files': {'/topic': ('std_msgs/msg/String', 52)},
    'sqlite3_zstd_file_compression': {
        '/parameter_events': ('rcl_interfaces/msg/ParameterEvent', 0),
        '/rosout': ('rcl_interfaces/msg/Log', 0)},
    'sqlite3_zstd_message_compression': {
        '/parameter_events': ('rcl_interfaces/msg/ParameterEvent', 0),
        '/rosout': ('rcl_interfaces/msg/Log', 758),
        '/topic': ('std_msgs/msg/String', 369)},
}


def _check(name, capsys, tmp_path):
    bag = REAL_BAGS / name
    assert main(['info', str(bag)]) == 0
    out = capsys.readouterr().out
    for topic, (msgtype, count) in EXPECTED[name].items():
        row = next(line for line in out.splitlines() if line.split()[:1] == [topic])
        assert row.split()[1:3] == [msgtype, str(count)], row
    csv = tmp_path / 'out.csv'
    assert main(['extract', str(bag), '--out', str(csv)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    line = err[0]
    assert line.startswith(f'fuzzy-yaw extract: error: {bag}: required topic missing: '
                           '/detections (vision_msgs/msg/Detection2DArray or '
                           'yolo_msgs/msg/DetectionArray)')
    assert 'parse' not in line.lower()
    for topic, (msgtype, count) in EXPECTED[name].items():
        assert f'{topic} ({msgtype}, {count} msgs)' in line
    assert not csv.exists()


def test_mcap_cdr_test(capsys, tmp_path):
    _check('mcap_cdr_test', capsys, tmp_path)


def test_sqlite3_cdr_test(capsys, tmp_path):
    _check('sqlite3_cdr_test', capsys, tmp_path)


def test_mcap_topics_and_service_events(capsys, tmp_path):
    _check('mcap_topics_and_service_events', capsys, tmp_path)
    # The topics we ask for are read despite the unparseable service-event schemas.
    bag = REAL_BAGS / 'mcap_topics_and_service_events'
    msgs = list(iter_raw_messages([bag], ['/test_topic1', '/test_topic2']))
    assert [m.topic for m in msgs] == ['/test_topic1', '/test_topic2']
    msg = deserializer_for([bag], ['/test_topic1'])(msgs[0].rawdata, msgs[0].msgtype)
    assert isinstance(msg.string_value, str)


def test_sqlite3_multiple_files(capsys, tmp_path):
    _check('sqlite3_multiple_files', capsys, tmp_path)
    # Split across three files, no stored definitions: the default store decodes them.
    bag = REAL_BAGS / 'sqlite3_multiple_files'
    msgs = list(iter_raw_messages([bag], ['/topic']))
    assert len(msgs) == 52 and [m.log_time_ns for m in msgs] == sorted(m.log_time_ns for m in msgs)
    assert isinstance(deserializer_for([bag])(msgs[0].rawdata, msgs[0].msgtype).data, str)


def test_sqlite3_zstd_file_compression(capsys, tmp_path):
    _check('sqlite3_zstd_file_compression', capsys, tmp_path)


def test_sqlite3_zstd_message_compression(capsys, tmp_path):
    _check('sqlite3_zstd_message_compression', capsys, tmp_path)
    bag = REAL_BAGS / 'sqlite3_zstd_message_compression'
    msgs = list(iter_raw_messages([bag], ['/topic']))
    assert len(msgs) == 369
    assert isinstance(deserializer_for([bag])(msgs[0].rawdata, msgs[0].msgtype).data, str)


def test_every_real_bag_has_a_test():
    assert sorted(p.name for p in REAL_BAGS.iterdir() if p.is_dir()) == sorted(EXPECTED)
