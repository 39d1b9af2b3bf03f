#!/usr/bin/env python3
"""Writes the DataFlash seeds of the fuzz target (tests/fuzz/dataflash_fuzz.cpp), from the
published message layout (0xA3 0x95 <type> <payload>; FMT, type 128, 89 bytes; docs/real-flights.md):

- tests/fuzz/corpus/dataflash/synthetic.bin: FMT of FMT, PARM, the messages read_dataflash_flight
  maps (IMU, GPS with a 3D fix, BARO, MAG, ATT, EKF1, EKF4), a type with every numeric format
  character and a text one, a few bytes of garbage (skipped) and a message cut at the end;
- tests/data/dataflash/crashes/format_redefined_wider.bin: a name whose FMT comes again with one
  more field after a message of the first layout (read out of bounds before the fix)."""
import pathlib
import struct

HEAD = b"\xa3\x95"
SIZES = {"b": 1, "B": 1, "M": 1, "h": 2, "H": 2, "c": 2, "C": 2, "i": 4, "I": 4, "e": 4, "E": 4,
         "L": 4, "f": 4, "n": 4, "d": 8, "q": 8, "Q": 8, "N": 16, "Z": 64, "a": 64}


def fmt(type_, name, format_, columns):
    length = 3 + sum(SIZES[c] for c in format_)
    payload = struct.pack("<BB4s16s64s", type_, length, name.encode(), format_.encode(), columns.encode())
    return HEAD + bytes([128]) + payload


def msg(type_, format_, *values):
    return HEAD + bytes([type_]) + struct.pack("<" + "".join(pack_char(c) for c in format_), *values)


def pack_char(c):
    return {"b": "b", "B": "B", "M": "B", "h": "h", "H": "H", "c": "h", "C": "H", "i": "i", "I": "I",
            "e": "i", "E": "I", "L": "i", "f": "f", "n": "4s", "d": "d", "q": "q", "Q": "Q", "N": "16s",
            "Z": "64s", "a": "64s"}[c]


FORMATS = {
    "IMU": (130, "Iffffff", "TimeMS,GyrX,GyrY,GyrZ,AccX,AccY,AccZ"),
    "GPS": (131, "BILLeECf", "Status,T,Lat,Lng,Alt,Spd,GCrs,VZ"),
    "BARO": (132, "If", "TimeMS,Alt"),
    "MAG": (133, "Ihhh", "TimeMS,MagX,MagY,MagZ"),
    "ATT": (134, "Iccc", "TimeMS,Roll,Pitch,Yaw"),
    "EKF1": (135, "Ifff", "TimeMS,PN,PE,PD"),
    "EKF4": (136, "Icccccc", "TimeMS,SV,SP,SH,SMX,SMY,SMZ"),
    "PARM": (129, "Nf", "Name,Value"),
    "ALL": (137, "bBMhHcCiIeELfdqQ", "b,B,M,h,H,c,C,i,I,e,E,L,f,d,q,Q"),
    "MSG": (138, "nZ", "Id,Message"),
}


def synthetic():
    out = bytearray(fmt(128, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns"))
    for name, (type_, format_, columns) in FORMATS.items():
        out += fmt(type_, name, format_, columns)
    out += msg(129, "Nf", b"COMPASS_DEC", 0.2)
    out += msg(138, "nZ", b"abc", b"synthetic log")
    out += b"\x00\xa3\x13garbage"  # skipped byte by byte
    for k in range(8):
        t = 1000 + 100 * k
        out += msg(130, "Iffffff", t, 0.01, -0.02, 0.0, 0.1, 0.0, -9.81)
        out += msg(131, "BILLeECf", 3 if k else 1, t, 473977420 + k, 85455940, 48800 + k, 150, 9000, -0.1)
        out += msg(132, "If", t, 5.0 + 0.1 * k)
        out += msg(133, "Ihhh", t, 200, -30, 400)
        out += msg(134, "Iccc", t, 10, -20, 9000)
        out += msg(135, "Ifff", t, 0.5 * k, 0.0, -5.0)
        out += msg(136, "Icccccc", t, 30, 40, 50, 10, 20, 5)
    out += msg(137, "bBMhHcCiIeELfdqQ", -1, 2, 3, -4, 5, -6, 7, -8, 9, -10, 11, 473977420, 1.5, 2.5, -12, 13)
    out += msg(130, "Iffffff", 9999, 0, 0, 0, 0, 0, 0)[:20]  # cut at the end: dropped
    return bytes(out)


def redefined_wider():
    out = bytearray(fmt(200, "TST", "f", "A,B"))
    out += msg(200, "f", 1.0)
    out += fmt(200, "TST", "ff", "A,B")
    out += msg(200, "ff", 2.0, 3.0)
    return bytes(out)


here = pathlib.Path(__file__).resolve().parent
(here / "corpus" / "dataflash" / "synthetic.bin").write_bytes(synthetic())
(here.parent / "data" / "dataflash" / "crashes" / "format_redefined_wider.bin").write_bytes(redefined_wider())
