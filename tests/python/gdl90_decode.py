"""A GDL90 decoder written from the FAA's GDL 90 Data Interface Specification
(560-1058-00 Rev A) and ForeFlight's GDL 90 Extended Specification, independent of
glass-ahrs' encoder: framing and its escapes (§2.2.1), the CRC-16 built by the ICD's own
table algorithm (§2.2.3), and the messages glass-ahrs sends: Heartbeat (ID 0), Ownship (10),
Ownship Geometric Altitude (11), ForeFlight ID and AHRS (0x65 sub-IDs 0 and 1) and the
Stratux/Levil AHRS (0x4C 0x45 0x01 0x01)."""

FLAG, ESC = 0x7E, 0x7D


def _table():
    t = []
    for i in range(256):
        crc = (i << 8) & 0xFFFF
        for _ in range(8):
            crc = ((crc << 1) ^ (0x1021 if crc & 0x8000 else 0)) & 0xFFFF
        t.append(crc)
    return t


CRC_TABLE = _table()


def crc16(msg):
    crc = 0
    for b in msg:
        crc = (CRC_TABLE[crc >> 8] ^ ((crc << 8) & 0xFFFF) ^ b) & 0xFFFF
    return crc


def frames(datagram):
    """The clear messages of a datagram; raises ValueError on a bad frame or FCS."""
    out = []
    i = 0
    while i < len(datagram):
        if datagram[i] != FLAG:
            raise ValueError("byte %d is not a flag" % i)
        j = datagram.index(FLAG, i + 1)
        body = bytearray()
        k = i + 1
        while k < j:
            b = datagram[k]
            if b == ESC:
                k += 1
                body.append(datagram[k] ^ 0x20)
            else:
                body.append(b)
            k += 1
        msg, fcs = bytes(body[:-2]), body[-2] | (body[-1] << 8)
        if crc16(msg) != fcs:
            raise ValueError("bad FCS")
        out.append(msg)
        i = j + 1
    return out


def _s(v, bits):
    return v - (1 << bits) if v & (1 << (bits - 1)) else v


def _i16(b):
    return _s((b[0] << 8) | b[1], 16)


def decode(msg):
    """(kind, fields) for one clear message."""
    mid = msg[0]
    if mid == 0:
        return "heartbeat", {
            "gps_valid": bool(msg[1] & 0x80),
            "utc_ok": bool(msg[2] & 0x01),
            "seconds": ((msg[2] >> 7) << 16) | msg[3] | (msg[4] << 8),
        }
    if mid in (10, 20):
        lat = _s((msg[5] << 16) | (msg[6] << 8) | msg[7], 24) * 180.0 / (1 << 23)
        lon = _s((msg[8] << 16) | (msg[9] << 8) | msg[10], 24) * 180.0 / (1 << 23)
        alt = (msg[11] << 4) | (msg[12] >> 4)
        misc = msg[12] & 0x0F
        h = (msg[14] << 4) | (msg[15] >> 4)
        v = ((msg[15] & 0x0F) << 8) | msg[16]
        return "ownship" if mid == 10 else "traffic", {
            "address": (msg[2] << 16) | (msg[3] << 8) | msg[4],
            "lat_deg": lat,
            "lon_deg": lon,
            "pressure_alt_ft": None if alt == 0xFFF else alt * 25 - 1000,
            "airborne": bool(misc & 0x08),
            "track_type": misc & 0x03,
            "nic": msg[13] >> 4,
            "nacp": msg[13] & 0x0F,
            "ground_speed_kt": None if h == 0xFFF else h,
            "vertical_fpm": None if v == 0x800 else _s(v, 12) * 64,
            "track_deg": msg[17] * 360.0 / 256.0,
            "emitter": msg[18],
            "call_sign": msg[19:27].decode("ascii"),
        }
    if mid == 11:
        f = (msg[3] << 8) | msg[4]
        return "geo_altitude", {
            "alt_ft": _i16(msg[1:3]) * 5,
            "vfom_m": None if (f & 0x7FFF) == 0x7FFF else f & 0x7FFF,
        }
    if mid == 0x65 and msg[1] == 0:
        return "foreflight_id", {
            "name": msg[11:19].rstrip(b"\0").decode("utf-8"),
            "long_name": msg[19:35].rstrip(b"\0").decode("utf-8"),
            "altitude_msl": bool(int.from_bytes(msg[35:39], "big") & 1),
        }
    if mid == 0x65 and msg[1] == 1:
        heading = (msg[6] << 8) | msg[7]
        tenths = lambda b: None if ((b[0] << 8) | b[1]) == 0x7FFF else _i16(b) / 10.0
        return "foreflight_ahrs", {
            "roll_deg": tenths(msg[2:4]),
            "pitch_deg": tenths(msg[4:6]),
            "heading_deg": None if heading == 0xFFFF else (heading & 0x7FFF) / 10.0,
            "heading_magnetic": bool(heading & 0x8000) and heading != 0xFFFF,
        }
    if msg[:4] == bytes([0x4C, 0x45, 0x01, 0x01]):
        tenths = lambda b: None if ((b[0] << 8) | b[1]) == 0x7FFF else _i16(b) / 10.0
        return "stratux_ahrs", {
            "roll_deg": tenths(msg[4:6]),
            "pitch_deg": tenths(msg[6:8]),
            "heading_deg": tenths(msg[8:10]),
            "slip_deg": tenths(msg[10:12]),
            "turn_rate_dps": tenths(msg[12:14]),
            "load_g": tenths(msg[14:16]),
        }
    return "unknown", {"id": mid}
