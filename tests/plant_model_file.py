"""Reading and editing a standalone FMU's resources/armrobot_plant.bin (its layout is documented
in armrobot/fmu/standalone.py), to damage it on purpose: where each variable's and each side's
fields lie, and a side's blob grown by one RANGES record with the file kept self-consistent."""

from __future__ import annotations

import struct
from dataclasses import dataclass

from armrobot.fmu.standalone import checksum

HEADER = 24
VARIABLE_FIELDS = 11  # vr, name, unit, causality, type, tunable, role, start, has a range, low, high
CAUSALITY = 3
BLOB_HEAD = 35  # version, time, state (4), max_step, sigma (2), mass (9), gravity (14), g (3)


@dataclass
class Side:
    at: int  # index of its "available" flag
    n_ranges_at: int
    sizes_at: int  # blob size, FORCES start, FORCES end, vector size, subject terms
    blob_size: int
    forces_at: int
    forces_end: int
    vector_size: int
    n_terms: int

    @property
    def vector_at(self) -> int:
        return self.sizes_at + 5


class ModelFile:
    def __init__(self, data: bytes):
        assert data[:8] == b"ARMPLANT"
        n_values, n_chars = struct.unpack_from("<2I", data, 12)
        self.values = list(struct.unpack_from(f"<{n_values}d", data, HEADER))
        self.strings = data[HEADER + 8 * n_values:]
        assert len(self.strings) == n_chars
        self.n_variables = int(self.values[12])
        at = 13 + VARIABLE_FIELDS * self.n_variables
        self.sides: list[Side | None] = []
        for _ in range(2):
            if not self.values[at]:
                self.sides.append(None)
                at += 1
                continue
            n_ranges_at = at + 6  # available, label, θ1 name and rotation, θ2 name and rotation
            sizes_at = n_ranges_at + 1 + 2 * int(self.values[n_ranges_at])
            side = Side(at, n_ranges_at, sizes_at, *map(int, self.values[sizes_at:sizes_at + 5]))
            self.sides.append(side)
            at = side.vector_at + side.vector_size * (1 + side.n_terms)
        assert at == len(self.values)

    def bytes(self) -> bytes:
        """The file, its header's checksum recomputed: a damage reaches the checks behind it."""
        body = struct.pack(f"<{len(self.values)}d", *self.values) + self.strings
        return b"ARMPLANT" + struct.pack("<4I", 1, len(self.values), len(self.strings), checksum(body)) + body

    def variable_field(self, k: int, field: int) -> int:
        """The value index of field `field` of the k-th variable record."""
        return 13 + VARIABLE_FIELDS * k + field

    def byte_range(self, index: int) -> tuple[int, int]:
        """The bytes of value `index` in the file."""
        return HEADER + 8 * index, HEADER + 8 * index + 8

    def forces_count(self, side: int) -> list[int]:
        """The value indices of side `side`'s FORCES count: in its vector and in each subject term."""
        s = self.sides[side]
        return [s.vector_at + t * s.vector_size + s.forces_at for t in range(1 + s.n_terms)]

    def add_range_record(self, side: int, record: tuple[float, float, float, float, float]) -> None:
        """One more RANGES record (c0 s1 s2 low high) in side `side`'s blob, every size and the
        subject terms made to agree: a consistent file whose blob has one range more than the side
        names and shows."""
        s = self.sides[side]
        rec = s.vector_at + s.forces_end  # INPUTS count, then 7 values per input, then RANGES
        rec += 1 + 7 * int(self.values[rec])
        count_at, insert = rec, rec + 1 + 5 * int(self.values[rec])
        offset = insert - s.vector_at
        for t in reversed(range(1 + s.n_terms)):  # the terms first: their indices shift with the vector
            base = s.vector_at + t * s.vector_size + offset
            self.values[base:base] = list(record) if t == 0 else [0.0] * 5
        self.values[count_at] += 1
        self.values[s.sizes_at] += 5  # blob size
        self.values[s.sizes_at + 3] += 5  # vector size
        self.__init__(self.bytes())
