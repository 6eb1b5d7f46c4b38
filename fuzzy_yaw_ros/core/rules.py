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

"""The shared 27-rule grid (paper appendix A), rule i = terms (i // 9, i // 3 % 3, i % 3)."""

TERMS = {
    'c_x': ('Left', 'Center', 'Right'),
    'area': ('Far', 'Mid', 'Near'),
    'aspect_ratio': ('Wide', 'Normal', 'Tall'),
}

OUTPUT_LABELS = ('SharpLeft', 'Left', 'Zero', 'Right', 'SharpRight')

# (c_x, area, aspect_ratio) term indices of the 27 rules, in table order.
N_RULES = 27
RULES = tuple((i // 9, (i // 3) % 3, i % 3) for i in range(N_RULES))

# The appendix's Mamdani consequents D_i, in the same order: the spec.
MAMDANI_CONSEQUENTS = (
    'Left', 'Left', 'SharpLeft', 'Left', 'Left', 'SharpLeft',
    'SharpLeft', 'SharpLeft', 'SharpLeft',
    'Zero', 'Zero', 'Zero', 'Zero', 'Zero', 'Zero', 'Zero', 'Zero', 'Zero',
    'Right', 'Right', 'SharpRight', 'Right', 'Right', 'SharpRight',
    'SharpRight', 'SharpRight', 'SharpRight',
)


def antecedent_names(rule_index: int) -> tuple[str, str, str]:
    """('Left', 'Far', 'Wide') for rule 0, and so on."""
    ic, ia, ir = RULES[rule_index]
    return TERMS['c_x'][ic], TERMS['area'][ia], TERMS['aspect_ratio'][ir]


def antecedent_text(rule_index: int) -> str:
    """'IF c_x is Left AND area is Far AND aspect_ratio is Wide'."""
    c, a, r = antecedent_names(rule_index)
    return f'IF c_x is {c} AND area is {a} AND aspect_ratio is {r}'
