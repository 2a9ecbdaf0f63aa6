"""
The names of the input rules: why a message is dropped, and how joint states were paired.

The rules themselves are written once, in ``doc/input-rules.md``; these are the keys under
which the monitor counts them (the ``input`` status, the analyser's summary).
"""

#: Why a message is dropped or skipped: each reason is a row of doc/input-rules.md.
REJECTION_REASONS = ('malformed', 'length_mismatch', 'duplicate_names', 'empty_name',
                     'no_known_joints', 'stamp_not_increasing', 'non_finite', 'unknown_joint',
                     'no_motor_state', 'frozen')
#: How dual-encoder joint states found their motor state, or that they came before the first
#: motor state did and found none (counted, not rejections).
PAIRINGS = ('paired_exact', 'paired_approximate', 'unpaired_before_motor_states')


class InputCounts:
    """Messages received and accepted per topic, rejected per reason, and the pairings."""

    def __init__(self):
        self.received = {'joint_states': 0, 'motor_states': 0, 'command_states': 0}
        self.accepted = {'joint_states': 0, 'motor_states': 0, 'command_states': 0}
        self.rejected = dict.fromkeys(REJECTION_REASONS, 0)
        self.pairings = dict.fromkeys(PAIRINGS, 0)

    def reject(self, reason, count):
        """Count ``count`` messages rejected (or skipped) for ``reason``."""
        self.rejected[reason] += int(count)
