"""The wire protocol: CRC, framing, resynchronisation, lost-frame counting."""
import random

import pytest
from xytable_contract import wire as P


def _crc_bitwise(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE by its definition, bit by bit (the independent computation)."""
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


def test_crc_check_value():
    assert P.crc16_ccitt(b'123456789') == 0x29B1      # CRC-16/CCITT-FALSE reference value
    assert _crc_bitwise(b'123456789') == 0x29B1


def test_crc_equals_the_bitwise_definition_on_every_length_and_seed():
    import random
    rng = random.Random(7)
    for n in range(0, 80):
        data = bytes(rng.randrange(256) for _ in range(n))
        for seed in (0xFFFF, 0x0000, rng.randrange(0x10000)):
            assert P.crc16_ccitt(data, seed) == _crc_bitwise(data, seed), (n, seed)


@pytest.mark.parametrize('ftype,fields', [(P.SETPOINT, (17, -2048, 2047)), (P.ARM, (5000, 1, 10)),
                                          (P.STOP, ()), (P.SAMPLE, (3, -123456, 99, 1)),
                                          (P.HELLO, (0xDEADBEEF, 1, 0)),
                                          (P.COUNTERS, (1, 2, 3, 4, 5, 6, 7)),
                                          (P.FAULT, (812, P.FAULT_TRAVEL_LIMIT, 1, 131072, -5))])
def test_round_trip(ftype, fields):
    frames = P.FrameParser().feed(P.encode(ftype, 42, *fields))
    assert frames == [P.Frame(ftype, 42, fields)]


def test_split_delivery_garbage_and_corruption():
    rng = random.Random(3)
    good = [P.encode(P.SAMPLE, i, i, -i, 2 * i, 0) for i in range(50)]
    stream = b''
    for i, f in enumerate(good):
        if i % 7 == 3:
            f = f[:6] + bytes([f[6] ^ 0x10]) + f[7:]        # corrupted: CRC fails
        stream += bytes(rng.randrange(256) for _ in range(rng.randrange(4))) + f
    parser = P.FrameParser()
    out = []
    pos = 0
    while pos < len(stream):                                 # arbitrary read sizes
        n = rng.randrange(1, 30)
        out += parser.feed(stream[pos:pos + n])
        pos += n
    received = [f.fields[0] for f in out]
    corrupted = [i for i in range(50) if i % 7 == 3]
    assert received == [i for i in range(50) if i not in corrupted]
    assert parser.crc_errors >= len(corrupted) - 1
    assert parser.seq_gaps == len(corrupted)                 # each corrupted frame is a lost one


def test_wrong_length_is_rejected():
    body = bytes([P.SAMPLE]) + (5).to_bytes(2, 'little') + bytes([3]) + b'abc'
    frame = P.SYNC + body + P.crc16_ccitt(body).to_bytes(2, 'little')
    parser = P.FrameParser()
    assert parser.feed(frame) == [] and parser.bad_frames == 1


def test_sequence_wraps_without_a_gap():
    parser = P.FrameParser()
    parser.feed(P.encode(P.STOP, 0xFFFF) + P.encode(P.STOP, 0))
    assert parser.seq_gaps == 0
