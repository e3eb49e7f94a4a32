"""Python animation sources: one that keeps the contract, and one for each way of breaking it."""

import math

import numpy as np


class Stream:
    """Opens a jaw that opens and closes once a second, and a smile weight."""

    faps = [3, 53, 54]
    morph_targets = ["smile"]
    frame_rate = 25.0

    def __init__(self, amplitude, seconds):
        self.amplitude = amplitude
        self.duration = seconds

    def sample(self, t):
        jaw = self.amplitude * 0.5 * (1.0 - math.cos(2.0 * math.pi * t))
        return np.array([jaw, jaw / 4.0, jaw / 4.0]), [min(t / self.duration, 1.0)]


class Wave:
    name = "wave"
    description = "the jaw opens once a second; a smile grows over the take"
    params = {"amplitude": (400.0, "open_jaw at the top, in MNS units"), "seconds": 2.0}

    def open(self, input, params):
        return Stream(params["amplitude"], params["seconds"])


def lines(input):
    """The lines of the text file `input`: a stream that reads its input."""
    with open(input, encoding="utf-8") as file:
        return [float(line) for line in file if line.strip()]


class Readout:
    name = "readout"
    description = "open_jaw from a text file of one number a line, at 10 per second"

    def open(self, input, params):
        values = lines(input)

        class Opened:
            faps = [3]
            frame_rate = 10.0
            duration = len(values) / 10.0

            def sample(self, t):
                return [values[min(int(t * 10.0), len(values) - 1)]]

        return Opened()


class Flat:
    faps = [3, 4]
    duration = 1.0

    def __init__(self, sample):
        self.sample = sample


def lookup(t):
    table = {}
    return table[round(t)]


class RaisesInSample:
    name = "raises-in-sample"

    def open(self, input, params):
        return Flat(lookup)


class WrongShape:
    name = "wrong-shape"

    def open(self, input, params):
        return Flat(lambda t: np.zeros(3))


class NanValue:
    name = "nan-value"

    def open(self, input, params):
        return Flat(lambda t: [100.0, math.nan] if t > 0.5 else [100.0, 0.0])


class BadFap:
    name = "bad-fap"

    def open(self, input, params):
        stream = Flat(lambda t: [0.0, 0.0])
        stream.faps = [2, 3]
        return stream


class RaisesInOpen:
    name = "raises-in-open"

    def open(self, input, params):
        return Flat(lines(input))


SOURCES = [Wave, Readout, RaisesInSample, WrongShape, NanValue, BadFap, RaisesInOpen]
