#!/usr/bin/env python3
"""Writes tests/fuzz/corpus/ulog/synthetic.ulg: a small ULog with every common message type
(flag bits, formats with a nested type and padding, info, parameter, subscriptions, data, a
logged message, a sync and a dropout), written from the published format (docs/ulog.md)."""
import pathlib
import struct


def message(kind, payload):
    return struct.pack("<HB", len(payload), ord(kind)) + payload


def info(kind, key, value):
    key = key.encode()
    return message(kind, bytes([len(key)]) + key + value)


out = bytearray(b"ULog\x01\x12\x35" + bytes([1]) + struct.pack("<Q", 1000))
out += message("B", bytes(8) + bytes(8) + bytes(24))
out += message("F", b"vec3:float[3] xyz;")
out += message("F", b"pose:uint64_t timestamp;vec3 position;uint8_t flag;uint8_t[3] _padding0;int32_t count;")
out += info("I", "char[9] sys_name", b"synthetic")
out += info("I", "uint32_t ver_hw_subtype", struct.pack("<I", 7))
out += info("P", "float MC_ROLL_P", struct.pack("<f", 6.5))
out += info("P", "int32_t SYS_AUTOSTART", struct.pack("<i", 4001))
out += message("A", struct.pack("<BH", 0, 0) + b"pose")
out += message("A", struct.pack("<BH", 1, 1) + b"pose")
for i in range(4):
    sample = struct.pack("<Q3fB3xi", 2000 + 1000 * i, 0.1 * i, -0.2 * i, -5.0, i % 2, i)
    out += message("D", struct.pack("<H", i % 2) + sample)
    if i == 1:
        out += message("L", b"6" + struct.pack("<Q", 3500) + b"[commander] takeoff")
        out += message("S", bytes([0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12]))
        out += message("O", struct.pack("<H", 20))
        out += info("P", "float MC_ROLL_P", struct.pack("<f", 7.0))
pathlib.Path(__file__).with_name("corpus").joinpath("ulog", "synthetic.ulg").write_bytes(bytes(out))
