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

"""StepBar: the bar benchmark and fly draw, and its silence off a terminal."""

from fuzzy_yaw_ros.progress import StepBar


class FakeBar:
    """Records what a tqdm bar is told."""

    def __init__(self, **kw):
        self.kw, self.n, self.labels, self.refreshed, self.closed = kw, 0, [], [], False

    def set_postfix_str(self, label):
        self.labels.append(label)

    def update(self, n):
        self.n += n

    def refresh(self):
        self.refreshed.append(self.n)

    def close(self):
        self.closed = True


def _step_bar(total):
    made = []
    bar = StepBar(total, desc='fly', unit='sim s',
                  progress=lambda **kw: made.append(FakeBar(**kw)) or made[-1])
    return bar, made[0]


def test_segments_move_the_bar_within_their_share_of_the_total():
    bar, fake = _step_bar(60)
    assert bar.shown and fake.kw == {'total': 60, 'desc': 'fly', 'unit': 'sim s',
                                     'leave': False}
    first = bar.segment('seed 1 oracle', 30.0)
    first(10.4)
    first(30.0)
    second = bar.segment('seed 1 pinhole', 30.0)
    second(0.6)
    second(29.9)
    bar.close()
    assert fake.labels == ['seed 1 oracle', 'seed 1 pinhole']
    assert fake.refreshed == [10, 30, 31, 60] and fake.closed


def test_steps_count_and_name_the_last():
    bar, fake = _step_bar(4)
    bar.step('split 1/2 sugeno')
    bar.step('split 1/2 mamdani', 2)
    assert fake.n == 3 and fake.labels == ['split 1/2 sugeno', 'split 1/2 mamdani']


def test_silent_without_a_terminal_or_when_told(capsys):
    for bar in (StepBar(5, desc='fly', unit='sim s'),   # pytest's stderr is no terminal
                StepBar(5, desc='fly', unit='sim s', progress=False)):
        assert not bar.shown and bar.segment('x', 5) is None
        bar.step('x')
        bar.close()
    assert capsys.readouterr().err == ''
