"""
The shape of an oscillation in time, one row at a time.

Where a ringdown or a growth began, whether a swing grows steadily, rose at its onset, stands
out of what came before, or crosses zero as a sine does.

Plain tests on one row (oldest sample first) at a candidate frequency; :mod:`.estimate`
combines them into what an estimate rests on.
"""

import numpy as np

#: A ringdown fit reads at most this many cycles (more add little to its damping).
RINGDOWN_MAX_CYCLES = 30
#: Going back from the end, a half-cycle envelope off the recent fit's by more than this
#: factor (two in a row) is before the onset of the decay.
ONSET_TOLERANCE = 1.5

#: Passes of :func:`growth_onset` at most (each refits the growth's rate over its record), and
#: how far the refit's rate may be from the recent fit's (a share of it).
GROWTH_ONSET_PASSES, GROWTH_RATE_TOLERANCE = 4, 0.25
#: A growing oscillation rises in this share of its cycles, by this factor in all, no one cycle
#: by more than this share of the whole rise (a sudden onset, the step response of a move or a
#: stop, rises once and decays).
GROWTH_STEADY, GROWTH_FACTOR, GROWTH_MAX_STEP = 0.6, 1.3, 0.5

#: A ringdown rose at its onset: the band's peak over this many cycles before it is at most
#: this share of its peak over the first cycle after it.
RISE_CYCLES, RISE_FACTOR = 3, 1.0 / 3.0

#: A growth's newest cycle stands this many times above the window's RMS envelope over the
#: cycles before the recent record, of which there must be this many at least: the RMS of a
#: randomly excited mode's past is its own only over several of its envelope's correlation
#: times, 1 / (2 pi zeta) cycles (16 at zeta 0.01). Measured on such modes (zeta
#: 0.005-0.05): over an hour of 10 Hz ticks the ratio reached 3.5 in 3-12 ticks, 4 in 0-3
#: (zeta 0.05, whose quick swings are no steady rise); 200 starts (zeta 0.005-0.03, 2-12 Hz,
#: 20 s each) gave an ERROR in 2 with 3.5 and 5 cycles, in 1 with 30, in none with 4 and 30.
GROWTH_NOVELTY, GROWTH_PAST_CYCLES = 4.0, 30
#: The novelty asked where the past shows the mode itself, randomly excited and stable (see
#: :mod:`.estimate`): over a past of a few of its envelope's correlation times (270 cycles of
#: a zeta 0.005 mode: 8.5) the RMS is its own within some 25-35 %, and a random rise reached
#: 4.05 such RMS envelopes (once in 18 joint-hours, 18.6 Hz, zeta 0.005). Rayleigh: exp(-36)
#: at 6, exp(-16) with the RMS a third low.
GROWTH_NOVELTY_SEEN = 6.0

#: A steady oscillation: over this many cycles at least, its per-cycle amplitude (a least-
#: squares sine per cycle) spreads by at most this in log (1.4826 times the median absolute
#: deviation: the few cycles of a growth that has reached the past, or of a filter's start,
#: do not count). Sensor noise of a tenth of a sustained sine's amplitude spreads it by
#: 0.041-0.045 (20-8.4 samples a cycle); a randomly excited mode's envelope over 50 cycles by
#: 0.43-0.55 in the mean (zeta 0.005-0.05), and in none of 5 000 stretches of its slowest
#: (zeta 0.005) by 0.05 or less (its least: 0.089; measured, and ``test_vibration_shapes.py``).
STEADY_SPREAD, STEADY_CYCLES = 0.05, 50
#: The median absolute deviation of a normal sample times this is its standard deviation.
MAD_TO_SIGMA = 1.4826

#: A free decay leaves no oscillation at its frequency in its fit's residual beyond the noise
#: (:func:`free_decay`) of this share of its RMS envelope or more. Measured with every fit
#: asked (ringdown refits and decaying recent fits, before the other rules): a randomly excited
#: mode's decaying stretches, which the forcing goes on driving, left 0.02-0.03 at the least,
#: 5 % below 0.074-0.080, median 0.18-0.21 (3 x 15 minutes of ``bench_false_alarms``' 6
#: modes); the simulator's stop-and-go ringdowns 0.002 (p95), 0.054 at most; arms struck
#: while moving (``bench.arm_streams.struck_while_moving``, 3 seeds) 0.03-0.06 (p95) with the
#: model source, and with a torque sensor, whose noise is 20 dB below and the moves' inertial
#: deflection under the fit, 0.066-0.10 (p90-p95; at zeta 0.1, whose ringdown is short,
#: 0.098-0.15).
FORCED_SHARE = 0.08

#: An oscillation that is no free decay crosses zero regularly over its newest cycles: this
#: many of them, each half cycle within this share of half a period (noise's crossings spread
#: far wider; a randomly excited mode's do not).
REGULAR_CYCLES, REGULAR_TOLERANCE = 3, 0.5


def half_cycle_peaks(x, fs, frequency):
    """Return the peak |x - mean| of each half cycle of ``x`` (oldest first) and its length."""
    half = max(1, int(round(fs / (2.0 * frequency))))
    blocks = x.size // half
    if blocks == 0:
        return np.zeros(0), half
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
    # In log: no rate and age overflow the curve.
    age = (blocks - np.arange(blocks) - 0.5) * half / fs
    log_ratio = (np.log(np.maximum(envelope, 1e-300)) - np.log(max(amplitude_end, 1e-300))
                 - sigma * age)
    off = np.abs(log_ratio) > np.log(ONSET_TOLERANCE)
    # The newest block k whose two before it are off the curve (one, for k = 1).
    leaves = off[:-1].copy()
    leaves[1:] &= off[:-2]
    after = np.flatnonzero(leaves)
    k = int(after[-1]) + 1 if after.size else min(0, blocks - 1)
    # Block k is the first that follows the curve; it may straddle the onset: start after it.
    return x.size - (blocks - k - 1) * half


def growth_onset(x, fs, frequency, sigma, amplitude_end):
    """
    Return where the growth that ends the record began (an index of ``x``).

    As :func:`ringdown_onset` with the recent fit's rate ``sigma`` [1/s] (below 0: a growth)
    and ``amplitude_end``; then again with the rate and level of a line fitted to the log
    half-cycle envelope from there to the end, while that rate stays within
    :data:`GROWTH_RATE_TOLERANCE` of the recent fit's (one growth) and the onset moves back: a
    fit over the newest few cycles has its rate within some % only, and going back over tens
    of cycles of growth its curve leaves the envelope before the growth began (at zeta -0.02,
    10 Hz, after 65-70 cycles). A line over a steady past and a young growth has a lower rate:
    the first onset stays.
    """
    onset = ringdown_onset(x, fs, frequency, sigma, amplitude_end, True)
    for _ in range(GROWTH_ONSET_PASSES):
        envelope, half = half_cycle_peaks(x[onset:], fs, frequency)
        if envelope.size < 4 or not np.all(envelope > 0):
            break
        age = (envelope.size - np.arange(envelope.size) - 0.5) * half / fs
        slope, level = np.polyfit(age, np.log(envelope), 1)
        if abs(slope - sigma) > GROWTH_RATE_TOLERANCE * abs(sigma):
            break
        again = ringdown_onset(x, fs, frequency, slope, np.exp(level), True)
        if again >= onset:
            break
        onset = again
    return onset


def grows_steadily(x, fs, frequency):
    """
    Return whether the oscillation in ``x`` grows steadily (not a sudden onset).

    Per full cycle its amplitude (:func:`cycle_amplitudes`: an offset cancels, and at 8
    samples a cycle the largest sample's swing with the sampling phase, up to 8 %, does not
    count): growing when it rises in :data:`GROWTH_STEADY` of the cycles, by
    :data:`GROWTH_FACTOR` in all, and no one cycle's rise carries more than
    :data:`GROWTH_MAX_STEP` of it (a stop's new ringdown jumps once, then decays): over 4
    cycles at least (of 2 rises, one carries half the whole).
    """
    level = np.log(np.maximum(cycle_amplitudes(x, fs, frequency), 1e-300))
    if level.size < 4:
        return False
    steps = np.diff(level)
    rise = level[-1] - level[0]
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


def residual_oscillation(residual, fs, frequency, colour=1.0):
    """
    Return the amplitude of the oscillation at ``frequency`` left in a fit's ``residual`` (N,).

    Each whole cycle (the newest last; :func:`cycle_samples`, 5 at least) is fitted with an
    offset, a slope and a sine at ``frequency``: the mean of the sines' squared amplitudes,
    less what the noise alone gives them (the cycles' residual variance, times the noise's
    ``colour`` at the frequency: its spectral density there over its mean, through the fit's
    covariance). 0 where none is left, or with fewer than 2 cycles.
    """
    period = max(5, cycle_samples(fs, frequency))
    cycles = residual.size // period
    if cycles < 2:
        return 0.0
    blocks = residual[residual.size - cycles * period:].reshape(cycles, period)
    t = np.arange(period) / fs
    phase = 2 * np.pi * frequency * t
    design = np.stack([np.ones(period), t, np.cos(phase), np.sin(phase)], axis=1)
    unscaled = np.linalg.inv(design.T @ design)
    coefficients = blocks @ (unscaled @ design.T).T
    left = blocks - coefficients @ design.T
    variance = np.sum(left ** 2) / (cycles * (period - design.shape[1]))
    squared = np.mean(coefficients[:, 2] ** 2 + coefficients[:, 3] ** 2)
    noise = colour * variance * (unscaled[2, 2] + unscaled[3, 3])
    return float(np.sqrt(max(squared - noise, 0.0)))


def free_decay(residual, fs, frequency, damping_ratio, amplitude_start, colour):
    """
    Return whether a ringdown fit's record is a free decay: nothing goes on driving it.

    Its ``residual`` (N,) holds no oscillation at ``frequency`` [Hz] (:func:`residual_
    oscillation`, the noise's ``colour`` taken out) of :data:`FORCED_SHARE` of the fit's RMS
    envelope over the record (from ``amplitude_start`` at ``damping_ratio``) or more. A random
    forcing goes on through a decaying stretch of its mode's response, whose damping then is
    no longer the mode's.
    """
    sigma_t = damping_ratio * 2 * np.pi * frequency * residual.size / fs
    decay = (1.0 - np.exp(-2 * sigma_t)) / (2 * sigma_t) if sigma_t > 0 else 1.0
    envelope_rms = amplitude_start * np.sqrt(decay)
    left = residual_oscillation(residual, fs, frequency, colour)
    return bool(left < FORCED_SHARE * envelope_rms)


def cycle_samples(fs, frequency):
    """Return the samples of one cycle as :func:`cycle_amplitudes` cuts them (3 at least)."""
    return max(3, int(round(fs / frequency)))


def cycle_amplitudes(x, fs, frequency):
    """
    Return the amplitude of a sine at ``frequency`` fitted to each whole cycle of ``x``.

    Per cycle (the newest :func:`cycle_samples` samples, and so on back) a least-squares
    fit of a sin, a cos and a constant: exact for a sine, whatever its phase and however the
    period falls on the samples (a block's largest sample, or its projection on a sine, swings
    with the sampling phase by up to 1 - cos(pi / samples per half cycle)). Oldest first.
    """
    period = cycle_samples(fs, frequency)
    blocks = x.size // period
    tail = x[x.size - blocks * period:].reshape(blocks, period)
    phase = 2 * np.pi * frequency / fs * np.arange(blocks * period).reshape(blocks, period)
    basis = np.stack([np.sin(phase), np.cos(phase), np.ones_like(phase)], axis=2)
    normal = np.einsum('bpi,bpj->bij', basis, basis)
    right = np.einsum('bpi,bp->bi', basis, tail)
    solved = np.linalg.solve(normal, right[:, :, None])[:, :, 0]
    return np.hypot(solved[:, 0], solved[:, 1])


def steady_amplitude(x, fs, frequency):
    """
    Return the median cycle amplitude of ``x`` where it is a steady oscillation, else NaN.

    Steady: :data:`STEADY_CYCLES` whole cycles at least, whose amplitudes
    (:func:`cycle_amplitudes`) spread by :data:`STEADY_SPREAD` at most in log. A sustained
    line is; a randomly excited mode, or noise, is not.
    """
    amplitudes = cycle_amplitudes(x, fs, frequency)
    if amplitudes.size < STEADY_CYCLES or not np.all(amplitudes > 0):
        return np.nan
    level = np.log(amplitudes)
    middle = np.median(level)
    if MAD_TO_SIGMA * np.median(np.abs(level - middle)) > STEADY_SPREAD:
        return np.nan
    return float(np.exp(middle))


def stands_out(band_x, recent, fs, frequency, novelty):
    """
    Return whether an oscillation's newest cycle stands above what the window held before it.

    Before the recent record (the past), the oscillation was either random or steady:

    - its newest cycle's peak is ``novelty`` (:data:`GROWTH_NOVELTY`, or
      :data:`GROWTH_NOVELTY_SEEN`) times the past's RMS envelope (sqrt 2 x RMS) at least. A
      randomly excited stable mode's envelope reaches N of them with a probability of
      exp(-N^2) (Rayleigh): 1.1e-7 at 4; a growth out of the noise reaches it at once.
      Without :data:`GROWTH_PAST_CYCLES` cycles of past (the window's start), it cannot be
      told from a random rise: no;
    - or the past is a steady oscillation (:func:`steady_amplitude`) and the newest cycle's
      amplitude is :data:`GROWTH_FACTOR` times the past's median: a sustained oscillation
      that starts to grow (at zeta -0.02, 1.3 times in 2.1 cycles), where 4 times its own
      envelope would take 11 cycles.
    """
    period = fs / frequency
    past = band_x[:band_x.size - recent]
    if past.size < GROWTH_PAST_CYCLES * period:
        return False
    newest = np.abs(band_x[band_x.size - max(2, int(round(period))):]).max()
    if newest >= novelty * np.sqrt(2.0) * np.sqrt(np.mean(past ** 2)):
        return True
    steady = steady_amplitude(past, fs, frequency)
    if np.isnan(steady):
        return False
    # The newest cycle alone (the past holds 30 cycles at least, so there is one).
    last = band_x[band_x.size - cycle_samples(fs, frequency):]
    return bool(cycle_amplitudes(last, fs, frequency)[0] >= GROWTH_FACTOR * steady)


def crosses_regularly(x, fs, frequency):
    """
    Return whether the newest :data:`REGULAR_CYCLES` cycles of ``x`` cross zero as a sine does.

    About its mean, twice a cycle (within one), each half cycle within
    :data:`REGULAR_TOLERANCE` of half a period. A train of pulses (a move's inertial
    deflection, then a rest whose noise crosses at random) does not.
    """
    period = fs / frequency
    span = int(round(REGULAR_CYCLES * period))
    if span > x.size:
        return False
    tail = x[x.size - span:]
    sign = np.signbit(tail - tail.mean())
    crossings = np.flatnonzero(sign[1:] != sign[:-1])
    if abs(crossings.size - 2 * REGULAR_CYCLES) > 1:
        return False
    halves = np.diff(crossings)
    return bool(np.all(np.abs(halves - period / 2) <= REGULAR_TOLERANCE * period / 2))
