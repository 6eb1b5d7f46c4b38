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

"""Every error the package raises, under FuzzyYawError (docs/architecture.md, errors)."""


class FuzzyYawError(ValueError):
    """Base class of the package's errors: mostly bad input that the user can fix."""


class InputError(FuzzyYawError):
    """
    Bad feature or box values (non-finite, degenerate, out of the image).

    Fields, None when they do not apply: `row`, the 0-based index of the first
    bad row; `column`, the name of the bad column; `reason`, a short code for
    counters such as the node's (core.features.NON_FINITE and its siblings).
    """

    def __init__(self, message, row=None, column=None, reason=None):
        super().__init__(message)
        self.row = row
        self.column = column
        self.reason = reason


class SettingsError(FuzzyYawError):
    """Settings that cannot work (a simulator scene, say): the values, not the data."""


class LiveFlightError(FuzzyYawError):
    """The live flight could not run (no vision_msgs, the node did not start or match)."""


class StartupError(FuzzyYawError):
    """The node cannot start (model file, parameters, missing message package)."""


class ReplayError(FuzzyYawError):
    """The replay could not run (node did not start or match, nothing to send)."""


class OutputDirError(FuzzyYawError):
    """An --out directory a command may not replace (another command or a user made it)."""


class ModelFileError(FuzzyYawError):
    """A model file that cannot be read or does not validate."""


class DataFileError(FuzzyYawError):
    """A CSV or recording that cannot be read or lacks what is needed."""


class NotFittedError(FuzzyYawError, AttributeError):
    """
    A model used before fit() or load_model(): a programming error, not bad input.

    An AttributeError too, so hasattr() and getattr(model, name, default) keep
    answering "not there" for learned attributes of an unfitted model.
    """


class BagReadError(DataFileError):
    """Reading stopped part-way through a damaged recording."""


class DecodeError(FuzzyYawError):
    """A message whose bytes do not fit its type."""


class InflateError(FuzzyYawError):
    """Compressed data that is damaged or inflates beyond its limit."""


class WorkerLostError(FuzzyYawError):
    """A -j task whose worker process (or the thread feeding it) ended without its result."""
