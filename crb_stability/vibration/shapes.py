"""
The shape of an oscillation in time, one row at a time.

Where a ringdown began, whether a swing grows steadily, rose at its onset, stands out of what
came before, or crosses zero as a sine does.

Plain tests on one row (oldest sample first) at a candidate frequency; :mod:`.estimate`
combines them into what an estimate rests on.
"""

import numpy as np

#: A ringdown fit reads at most this many cycles (more add little to its damping).
RINGDOWN_MAX_CYCLES = 30
#: Going back from the end, a half-cycle envelope off the recent fit's by more than this
#: factor (two in a row) is before the onset of the decay.
ONSET_TOLERANCE = 1.5

#: A growing oscillation rises in this share of its cycles, by this factor in all, no one cycle
#: by more than this share of the whole rise (a sudden onset, the step response of a move or a
#: stop, rises once and decays).
GROWTH_STEADY, GROWTH_FACTOR, GROWTH_MAX_STEP = 0.6, 1.3, 0.5

#: A ringdown rose at its onset: the band's peak over this many cycles before it is at most
#: this share of its peak over the first cycle after it.
RISE_CYCLES, RISE_FACTOR = 3, 1.0 / 3.0

#: A growth's newest cycle stands this many times above the window's RMS envelope over the
#: cycles before the recent record, of which there must be this many at least.
GROWTH_NOVELTY, GROWTH_PAST_CYCLES = 3.5, 5

#: An oscillation that is no free decay crosses zero regularly over its newest cycles: this
#: many of them, each half cycle within this share of half a period (noise's crossings spread
#: far wider; a randomly excited mode's do not).
REGULAR_CYCLES, REGULAR_TOLERANCE = 3, 0.5


def half_cycle_peaks(x, fs, frequency):
    """Return the peak |x - mean| of each half cycle of ``x`` (oldest first) and its length."""
    half = max(1, int(round(fs / (2.0 * frequency))))
    blocks = x.size // half
    tail = x[x.size - blocks * half:]
    return np.abs(tail - tail.mean()).reshape(blocks, half).max(axis=1), half


def ringdown_onset(x, fs, frequency, sigma, amplitude_end, follows):
    """
    Return where the decay that ends the record began (an index of ``x``).

    Where the recent fit ``follows`` the record (it explains it: the ringdown still rings),
    going back from the end a ringdown's half-cycle envelope rises as the fit's envelope,
    ``amplitude_end`` exp(sigma (T - t)); the onset is where it leaves that curve (outside a
    factor :data:`ONSET_TOLERANCE` for two half cycles in a row: before a stop the arm moved,
    or an earlier ringdown rang with another phase). Where it does not (the ringdown has died
    into the noise), the onset is the envelope's largest half cycle within the last
    :data:`RINGDOWN_MAX_CYCLES` cycles. The block found may begin before the onset (a fit
    that includes what came before is biased), so the decay is taken from the block after it.
    """
    envelope, half = half_cycle_peaks(x, fs, frequency)
    blocks = envelope.size
    if not follows:
        first = max(0, blocks - 2 * RINGDOWN_MAX_CYCLES)
        k = first + int(np.argmax(envelope[first:]))
        return x.size - (blocks - k - 1) * half
    # Half-cycle peaks of a decaying sine sit between the envelope and a cos(pi / 2) below
    # it: compare with the curve at each block's middle.
    age = (blocks - np.arange(blocks) - 0.5) * half / fs
    predicted = amplitude_end * np.exp(np.clip(sigma * age, -40.0, 40.0))
    ratio = envelope / np.maximum(predicted, 1e-300)
    off = (ratio < 1.0 / ONSET_TOLERANCE) | (ratio > ONSET_TOLERANCE)
    # The newest block k whose two before it are off the curve (one, for k = 1).
    leaves = off[:-1].copy()
    leaves[1:] &= off[:-2]
    after = np.flatnonzero(leaves)
    k = int(after[-1]) + 1 if after.size else min(0, blocks - 1)
    # Block k is the first that follows the curve; it may straddle the onset: start after it.
    return x.size - (blocks - k - 1) * half


def grows_steadily(x, fs, frequency):
    """
    Return whether the oscillation in ``x`` grows steadily (not a sudden onset).

    Per full cycle its peak-to-peak swing (an offset or a half-cycle asymmetry cancels):
    growing when the swing rises in :data:`GROWTH_STEADY` of the cycles, by
    :data:`GROWTH_FACTOR` in all, and no one cycle's rise carries more than
    :data:`GROWTH_MAX_STEP` of it (a stop's new ringdown jumps once, then decays).
    """
    period = max(2, int(round(fs / frequency)))
    blocks = x.size // period
    if blocks < 3:
        return False
    cycles = x[x.size - blocks * period:].reshape(blocks, period)
    swing = np.log(np.maximum(cycles.max(axis=1) - cycles.min(axis=1), 1e-300))
    steps = np.diff(swing)
    rise = swing[-1] - swing[0]
    return bool(np.mean(steps > 0) >= GROWTH_STEADY and rise >= np.log(GROWTH_FACTOR)
                and steps.max() <= GROWTH_MAX_STEP * rise)


def rose_at(band_x, onset, fs, frequency):
    """
    Return whether the oscillation rose at ``onset``: a free decay's start, not a wander.

    The band's signal's peak over the :data:`RISE_CYCLES` cycles before the onset is at most
    :data:`RISE_FACTOR` of its peak over the first cycle after it (``onset`` is where the fit
    starts, up to half a cycle after the onset itself: the cycles before are taken from a
    cycle before it). A ringdown starts with the
    energy of a stop or a bump on a quieter joint; a randomly excited mode's envelope rises
    and falls and has no such start (there, a decaying stretch over a few cycles is no free
    decay, and its damping is not the mode's). An onset with too little before it (the
    window's start) cannot be told: no.
    """
    period = fs / frequency
    before = int(round(RISE_CYCLES * period))
    after = max(2, int(round(period)))
    if onset < before + after or onset + after > band_x.size:
        return False
    pre = np.abs(band_x[onset - after - before:onset - after]).max()
    post = np.abs(band_x[onset:onset + after]).max()
    return bool(pre <= RISE_FACTOR * post)


def stands_out(band_x, recent, fs, frequency):
    """
    Return whether an oscillation's newest cycle stands above what the window held before it.

    Its peak over the last cycle is :data:`GROWTH_NOVELTY` times the RMS envelope
    (sqrt 2 x RMS) of the band's signal before the recent record at least. A randomly
    excited stable mode's envelope reaches that with a probability of exp(-N^2) (Rayleigh):
    4.8e-6 at 3.5; a growth out of the noise reaches it at once. Without
    :data:`GROWTH_PAST_CYCLES` cycles before the recent record (the window's start), it cannot
    be told from a random rise: no.
    """
    period = fs / frequency
    past = band_x[:band_x.size - recent]
    if past.size < GROWTH_PAST_CYCLES * period:
        return False
    newest = np.abs(band_x[band_x.size - max(2, int(round(period))):]).max()
    return bool(newest >= GROWTH_NOVELTY * np.sqrt(2.0) * np.sqrt(np.mean(past ** 2)))


def crosses_regularly(x, fs, frequency):
    """
    Return whether the newest :data:`REGULAR_CYCLES` cycles of ``x`` cross zero as a sine does.

    About its mean, twice a cycle (within one), each half cycle within
    :data:`REGULAR_TOLERANCE` of half a period. A train of pulses (a move's inertial
    deflection, then a rest whose noise crosses at random) does not.
    """
    period = fs / frequency
    span = int(round(REGULAR_CYCLES * period))
    if span > x.size or span < 4:
        return False
    tail = x[x.size - span:]
    sign = np.signbit(tail - tail.mean())
    crossings = np.flatnonzero(sign[1:] != sign[:-1])
    if abs(crossings.size - 2 * REGULAR_CYCLES) > 1 or crossings.size < 3:
        return False
    halves = np.diff(crossings)
    return bool(np.all(np.abs(halves - period / 2) <= REGULAR_TOLERANCE * period / 2))
