"""A serial sensor on a real pseudo-terminal, for glass-ahrs' live tests.

An independent generator: NMEA sentences are built by pynmea2 and UBX frames by pyubx2
(their own encoders and checksums); the values expected back are what those libraries read
back from the bytes they made. The device side owns the pty master; the program under
test opens the slave through a symlink, like a real /dev/ttyUSB0, and the symlink is
removed and made again to pull and replug the "cable".

    sensor_peer.py script --link PATH --out DIR     the decoding test stream
    sensor_peer.py rate --link PATH --out DIR --secs S
                                                    1 kHz gyro + 10 Hz GPS for S seconds
    sensor_peer.py phases --link PATH --out DIR --secs S --mcap FILE [--drop-epoch K]
                          [--duplicate-epoch J]
                                                    a carrier-phase recording's first S
                                                    seconds in real time: its /imu/gyro as
                                                    $GYRO lines, its /gnss/phase epochs as
                                                    $PHASE lines (one per satellite; epoch
                                                    K's last satellite left out, epoch J's
                                                    first sent twice), read with
                                                    the official mcap reader
    sensor_peer.py level --link PATH --out DIR --secs S [--garbage N]
                                                    at rest (1 g on $ACCEL), array pitched
                                                    1.5°, rolled -0.8°
                                                    (and N bad lines of each kind)

It writes DIR/expect.json (the readings in order, per topic), DIR/sent-N.bin (every byte
written on connection N) and DIR/timeline.json (when it pulled the port; for `rate`, the
samples sent and when).
"""

import argparse
import json
import os
import pty
import random
import struct
import sys
import time
import tty

import pynmea2
from pynmea2.types.proprietary import ash
from pyubx2 import GET, UBXMessage, UBXReader


class Device:
    """A pty whose slave is reachable at `link`."""

    def __init__(self, link):
        self.link = link
        self.master, self.slave = pty.openpty()
        # Raw: no echo, no CR/NL translation before the program under test sets it.
        tty.setraw(self.slave)
        name = os.ttyname(self.slave)
        tmp = link + ".tmp"
        if os.path.lexists(tmp):
            os.unlink(tmp)
        os.symlink(name, tmp)
        os.replace(tmp, link)
        self.sent = bytearray()

    def write(self, data, pause=0.0):
        view = memoryview(data)
        while view:
            n = os.write(self.master, view)
            view = view[n:]
        self.sent += data
        if pause:
            time.sleep(pause)

    def pull(self):
        os.unlink(self.link)
        os.close(self.master)
        os.close(self.slave)


def nmea_checksum_line(body):
    """`$BODY*hh\\r\\n` with the checksum from pynmea2's own routine."""
    return ("$%s*%02X\r\n" % (body, pynmea2.NMEASentence.checksum(body))).encode()


class Script:
    def __init__(self, seed, gyro_dt_us=10_000):
        self.rng = random.Random(seed)
        self.gyro_dt_us = gyro_dt_us
        self.expect = {
            "/imu/gyro": [],
            "/imu/accel": [],
            "/gps/attitude": [],
            "/gps/baseline": [],
            "/gps/fix": [],
            "gps_readings": 0,
        }
        self.t_us = 1_000_000
        self.itow = 100_000
        # NMEA epochs: UTC ms since midnight, the previous GGA's (UTC ms, altitude), and
        # the latest valid velocity as pynmea2 read it back.
        self.utc_ms = 12 * 3600 * 1000
        self.prev_gga = None
        self.alt = 800.0

    # --- generators; each returns bytes and notes what must be decoded from them ---

    def gyro_line(self):
        self.t_us += self.gyro_dt_us
        p, q, r = (round(self.rng.uniform(-30, 30), 4) for _ in range(3))
        body = "GYRO,%d,%.4f,%.4f,%.4f" % (self.t_us, p, q, r)
        self.expect["/imu/gyro"].append({"p_dps": p, "q_dps": q, "r_dps": r})
        return nmea_checksum_line(body)

    def accel_line(self):
        """$ACCEL of the gyro's clock: specific force in m/s² along the IMU's axes."""
        x, y, z = (round(self.rng.uniform(-40, 40), 4) for _ in range(3))
        body = "ACCEL,%d,%.4f,%.4f,%.4f" % (self.t_us, x, y, z)
        self.expect["/imu/accel"].append({"x_mps2": x, "y_mps2": y, "z_mps2": z})
        return nmea_checksum_line(body)

    def hdt(self, empty=False):
        h = "" if empty else "%.2f" % self.rng.uniform(0, 359.99)
        msg = pynmea2.HDT("GP", "HDT", (h, "T"))
        back = pynmea2.parse(str(msg))
        if back.heading is None:
            self.expect["/gps/baseline"].append({"heading_deg": 0.0, "valid": False})
        else:
            self.expect["/gps/baseline"].append({"heading_deg": float(back.heading), "valid": True})
        return (str(msg) + "\r\n").encode()

    def pashr_rt300(self, aided=True):
        fields = [
            "R",
            "085335.000",
            "%.2f" % self.rng.uniform(0, 359.99),
            "T",
            "%+06.2f" % self.rng.uniform(-60, 60),
            "%+06.2f" % self.rng.uniform(-30, 30),
            "+00.00",
            "0.101",
            "0.113",
            "0.267",
            "1" if aided else "0",
            "1",
        ]
        msg = ash.ASHRATT("ASH", fields)
        back = pynmea2.parse(str(msg))
        self.expect["/gps/attitude"].append(
            {
                "yaw_deg": float(back.true_heading),
                "pitch_deg": float(back.pitch),
                "roll_deg": float(back.roll),
                "valid": aided,
                "sigma_deg": [
                    float(back.heading_accuracy),
                    float(back.pitch_accuracy),
                    float(back.roll_accuracy),
                ],
            }
        )
        return (str(msg) + "\r\n").encode()

    def pashr_hpr(self, fixed=True):
        fields = [
            "R",
            "HPR",
            "085335.00",
            "%.2f" % self.rng.uniform(0, 359.99),
            "%+06.2f" % self.rng.uniform(-30, 30),
            "%+07.2f" % self.rng.uniform(-60, 60),
            "0.003",
            "0.021",
            "0" if fixed else "1",
            "0",
            "0",
            "1.9",
        ]
        msg = ash.ASHRHPR("ASH", fields)
        back = pynmea2.parse(str(msg))
        self.expect["/gps/attitude"].append(
            {
                "yaw_deg": float(back.heading),
                "pitch_deg": float(back.pitch),
                "roll_deg": float(back.roll),
                "valid": fixed,
            }
        )
        return (str(msg) + "\r\n").encode()

    def nav_att(self, accurate=True):
        self.itow += 100
        m = UBXMessage(
            "NAV",
            "NAV-ATT",
            GET,
            iTOW=self.itow,
            version=0,
            roll=round(self.rng.uniform(-60, 60), 5),
            pitch=round(self.rng.uniform(-30, 30), 5),
            heading=round(self.rng.uniform(0, 359.9), 5),
            accRoll=0.5,
            accPitch=0.4,
            accHeading=0.9 if accurate else 0.0,
        )
        b = m.serialize()
        back = UBXReader.parse(b)
        e = {
            "yaw_deg": back.heading,
            "pitch_deg": back.pitch,
            "roll_deg": back.roll,
            "valid": accurate,
        }
        if accurate:
            e["sigma_deg"] = [back.accHeading, back.accPitch, back.accRoll]
        self.expect["/gps/attitude"].append(e)
        return b

    def relposned(self, carr=2, ref_obs_miss=0, heading_valid=1):
        self.itow += 100
        n, e, d = (self.rng.randint(-150, 150) for _ in range(3))
        m = UBXMessage(
            "NAV",
            "NAV-RELPOSNED",
            GET,
            version=1,
            iTOW=self.itow,
            relPosN=n,
            relPosE=e,
            relPosD=d,
            relPosLength=max(1, round((n * n + e * e + d * d) ** 0.5)),
            relPosHeading=round(self.rng.uniform(0, 359.9), 5),
            _HPrelPosN=0.12,
            _HPrelPosE=-0.07,
            _HPrelPosD=0.05,
            accN=0.5,
            accE=0.5,
            accD=1.2,
            accLength=0.5,
            accHeading=0.25,
            gnssFixOK=1,
            diffSoln=1,
            relPosValid=1,
            carrSoln=carr,
            isMoving=1,
            refObsMiss=ref_obs_miss,
            relPosHeadingValid=heading_valid,
        )
        b = m.serialize()
        back = UBXReader.parse(b)
        if carr != 3:
            horizontal = (back.relPosN ** 2 + back.relPosE ** 2) ** 0.5
            import math

            self.expect["/gps/baseline"].append(
                {
                    "heading_deg": back.relPosHeading,
                    "elevation_deg": math.degrees(math.atan2(-back.relPosD, horizontal)),
                    "length_m": back.relPosLength / 100.0,
                    "valid": carr == 2 and ref_obs_miss == 0 and heading_valid == 1,
                }
            )
        return b

    def esf_raw(self):
        payload = struct.pack("<I", 0)
        rates = []
        for axis_type in (14, 13, 5):
            raw = self.rng.randint(-(2**23), 2**23 - 1)
            payload += struct.pack("<I", (axis_type << 24) | (raw & 0xFFFFFF))
            payload += struct.pack("<I", 1234)
            rates.append(raw / 4096.0)
        # The accelerometer's three axes after the gyro's (types 16, 17, 18; 2^-10 m/s²).
        for axis_type in (16, 17, 18):
            raw = self.rng.randint(-40 * 1024, 40 * 1024)
            payload += struct.pack("<I", (axis_type << 24) | (raw & 0xFFFFFF))
            payload += struct.pack("<I", 1234)
        b = UBXMessage("ESF", "ESF-RAW", GET, payload=payload).serialize()
        # Read back by pyubx2, then the 24-bit fields by the interface description.
        back = UBXReader.parse(b)
        vals = []
        for i in (1, 2, 3):
            word = struct.unpack("<I", getattr(back, "data_%02d" % i))[0]
            v = word & 0xFFFFFF
            if v & 0x800000:
                v -= 1 << 24
            vals.append(v / 4096.0)
        assert vals == rates
        self.expect["/imu/gyro"].append({"p_dps": vals[0], "q_dps": vals[1], "r_dps": vals[2]})
        acc = []
        for i in (4, 5, 6):
            word = struct.unpack("<I", getattr(back, "data_%02d" % i))[0]
            assert word >> 24 == 12 + i
            v = word & 0xFFFFFF
            if v & 0x800000:
                v -= 1 << 24
            acc.append(v / 1024.0)
        self.expect["/imu/accel"].append({"x_mps2": acc[0], "y_mps2": acc[1], "z_mps2": acc[2]})
        return b

    @staticmethod
    def nmea_angle(value, degree_digits):
        d = int(abs(value))
        m = (abs(value) - d) * 60.0
        return "%0*d%07.4f" % (degree_digits, d, m)

    def nmea_epoch(self, quality="1", vtg=False):
        """One NMEA epoch: RMC (or VTG) with the velocity, then GGA with the position."""
        self.utc_ms += 200
        ms = self.utc_ms
        hhmmss = "%02d%02d%02d.%02d" % (ms // 3600000, ms // 60000 % 60, ms // 1000 % 60, ms % 1000 // 10)
        lat = self.rng.uniform(-60, 60)
        lon = self.rng.uniform(-179, 179)
        ns, ew = ("N" if lat >= 0 else "S"), ("E" if lon >= 0 else "W")
        lat_s, lon_s = self.nmea_angle(lat, 2), self.nmea_angle(lon, 3)
        knots = "%.1f" % self.rng.uniform(0, 150)
        track = "%.1f" % self.rng.uniform(0, 359.9)
        if vtg:
            vel = pynmea2.VTG("GP", "VTG", (track, "T", "", "M", knots, "N", "", "K", "A"))
        else:
            vel = pynmea2.RMC(
                "GN", "RMC", (hhmmss, "A", lat_s, ns, lon_s, ew, knots, track, "181226", "", "", "A")
            )
        back_vel = pynmea2.parse(str(vel))
        speed = float(back_vel.spd_over_grnd_kts if vtg else back_vel.spd_over_grnd) * 1852.0 / 3600.0
        course = float(back_vel.true_track if vtg else back_vel.true_course)
        self.alt = min(4000.0, max(-50.0, self.alt + self.rng.uniform(-3, 3)))
        alt = "%.1f" % self.alt
        talker = self.rng.choice(["GP", "GN", "GL", "GA"])
        gga = pynmea2.GGA(
            talker,
            "GGA",
            (hhmmss, lat_s, ns, lon_s, ew, quality, "%02d" % self.rng.randint(4, 20), "0.9", alt, "M", "46.9", "M", "", ""),
        )
        back = pynmea2.parse(str(gga))
        self.expect["gps_readings"] += 2
        if quality == "0":
            self.prev_gga = None
            self.expect["/gps/fix"].append({"fix": "none"})
        else:
            t = back.timestamp
            utc = ((t.hour * 60 + t.minute) * 60 + t.second) * 1000 + t.microsecond // 1000
            altitude = float(back.altitude)
            if self.prev_gga is not None and 0 < utc - self.prev_gga[0] <= 2000:
                self.expect["/gps/fix"].append(
                    {
                        "lat_deg": back.latitude,
                        "lon_deg": back.longitude,
                        "alt_msl_m": altitude,
                        "ground_speed_mps": speed,
                        "track_deg": course,
                        "vertical_speed_mps": (altitude - self.prev_gga[1]) / ((utc - self.prev_gga[0]) / 1000.0),
                        "fix": "rtk" if quality in ("4", "5") else "3d",
                        "num_sv": int(back.num_sats),
                    }
                )
            self.prev_gga = (utc, altitude)
        return (str(vel) + "\r\n" + str(gga) + "\r\n").encode()

    def nmea_vtg_epoch(self):
        return self.nmea_epoch(vtg=True)

    def nav_pvt(self, fix_type=3, gnss_fix_ok=1, carr_soln=0):
        self.itow += 100
        m = UBXMessage(
            "NAV",
            "NAV-PVT",
            GET,
            iTOW=self.itow,
            fixType=fix_type,
            gnssFixOk=gnss_fix_ok,
            carrSoln=carr_soln,
            numSV=self.rng.randint(4, 30),
            lon=round(self.rng.uniform(-180, 180), 7),
            lat=round(self.rng.uniform(-90, 90), 7),
            height=1000,
            hMSL=self.rng.randint(-100_000, 5_000_000),
            hAcc=self.rng.randint(10, 20_000),
            vAcc=self.rng.randint(10, 30_000),
            velD=self.rng.randint(-20_000, 20_000),
            gSpeed=self.rng.randint(0, 90_000),
            headMot=round(self.rng.uniform(0, 359.99999), 5),
        )
        b = m.serialize()
        back = UBXReader.parse(b)
        self.expect["gps_readings"] += 1
        if not back.gnssFixOk or back.fixType not in (2, 3, 4):
            kind = "none"
        elif back.fixType == 2:
            kind = "2d"
        else:
            kind = "rtk" if back.carrSoln == 2 else "3d"
        self.expect["/gps/fix"].append(
            {
                "lat_deg": back.lat,
                "lon_deg": back.lon,
                "alt_msl_m": back.hMSL / 1000.0,
                "ground_speed_mps": back.gSpeed / 1000.0,
                "track_deg": back.headMot % 360.0,
                "vertical_speed_mps": -back.velD / 1000.0,
                "fix": kind,
                "num_sv": back.numSV,
                "h_acc_m": back.hAcc / 1000.0,
                "v_acc_m": back.vAcc / 1000.0,
            }
        )
        return b

    def junk(self, ending=b""):
        n = self.rng.randint(1, 40)
        body = bytes(self.rng.choice(b"abcxyz0123\x00\xff\x7f,*\r\n") for _ in range(n))
        return body + ending

    @staticmethod
    def corrupt(frame):
        """The frame with one payload byte changed: its checksum no longer matches."""
        b = bytearray(frame)
        i = len(b) // 2
        b[i] = (b[i] + 1) % 256 if b[i] not in (ord("$"), 0xB5, ord("*")) else b[i]
        if bytes(b) == frame:
            b[i - 1] ^= 0x01
        return bytes(b)


def script(args):
    s = Script(7)
    timeline = {}
    dev = Device(args.link)
    time.sleep(args.settle)
    messages = [
        s.hdt,
        s.pashr_rt300,
        s.pashr_hpr,
        s.nav_att,
        s.relposned,
        s.esf_raw,
        s.accel_line,
        s.nmea_epoch,
        s.nav_pvt,
        s.nmea_vtg_epoch,
    ]
    # 1. Every kind, between gyro lines, with junk runs that end in partial sync
    #    sequences, corrupted copies (never to be decoded) and invalid epochs.
    endings = [b"", b"\xb5", b"$", b"\xb5\x62", b"$GP", b"\xb5\xb5"]
    for k in range(60):
        dev.write(s.gyro_line())
        dev.write(s.junk(endings[k % len(endings)]))
        dev.write(messages[k % len(messages)]())
        if k % 5 == 0:
            # Corrupt a frame whose readings were not noted: it must be lost alone.
            scratch = Script(1000 + k)
            dev.write(Script.corrupt(scratch.nav_att()))
            dev.write(Script.corrupt(scratch.hdt()))
        time.sleep(0.004)
    dev.write(s.hdt(empty=True))
    dev.write(s.pashr_rt300(aided=False))
    dev.write(s.pashr_hpr(fixed=False))
    dev.write(s.nav_att(accurate=False))
    dev.write(s.relposned(carr=1))
    dev.write(s.relposned(ref_obs_miss=1))
    dev.write(s.relposned(heading_valid=0))
    # carrSoln = 3 is reserved: the ublox crate would panic on it; glass-ahrs refuses it.
    dev.write(s.relposned(carr=3))
    # Fixes of every kind; an NMEA outage (quality 0), then the climb primed again.
    dev.write(s.nav_pvt(fix_type=2))
    dev.write(s.nav_pvt(carr_soln=2))
    dev.write(s.nav_pvt(gnss_fix_ok=0))
    dev.write(s.nav_pvt(fix_type=1))
    dev.write(s.nmea_epoch(quality="4"))
    dev.write(s.nmea_epoch(quality="0"))
    dev.write(s.nmea_epoch())
    dev.write(s.nmea_epoch())
    dev.write(s.gyro_line())
    # 2. Split writes at every byte boundary.
    for make in (s.hdt, s.nav_att, s.gyro_line):
        for cut in range(1, 60):
            frame = make()
            cut = min(cut, len(frame) - 1)
            dev.write(frame[:cut], pause=0.002)
            dev.write(frame[cut:], pause=0.002)
    # 3. Pull the cable.
    dev.write(s.gyro_line())
    time.sleep(0.05)
    sent = [bytes(dev.sent)]
    dev.pull()
    timeline["pulled_after_last_write"] = True
    time.sleep(args.gap)
    # 4. Plug it back in: the program must pick it up without a restart.
    dev = Device(args.link)
    time.sleep(args.settle)
    for k in range(20):
        dev.write(s.gyro_line())
        dev.write(messages[k % len(messages)]())
        time.sleep(0.004)
    time.sleep(0.05)
    sent.append(bytes(dev.sent))
    dev.pull()
    finish(args, s.expect, sent, timeline)


def rate(args):
    """1 kHz $GYRO lines and 10 Hz NAV-ATT for --secs seconds, in real time."""
    s = Script(3, gyro_dt_us=1000)
    dev = Device(args.link)
    time.sleep(args.settle)
    start = time.monotonic()
    n = 0
    # (CLOCK_MONOTONIC s, the last $GYRO time stamp written by then, µs), every ~50 ms: a
    # test can tell what had been sent at any moment.
    writes = []
    while True:
        now = time.monotonic() - start
        if now >= args.secs:
            break
        target = int(now * 1000) + 1
        chunk = bytearray()
        while n < target:
            chunk += s.gyro_line()
            if n % 100 == 0:
                chunk += s.nav_att()
            n += 1
        dev.write(bytes(chunk))
        if not writes or time.monotonic() - writes[-1][0] >= 0.05:
            writes.append((time.monotonic(), s.t_us))
        time.sleep(0.001)
    time.sleep(0.05)
    sent = [bytes(dev.sent)]
    dev.pull()
    finish(args, s.expect, sent, {"secs": args.secs, "gyro": n, "first_t_us": 1_000_000 + s.gyro_dt_us,
                                  "dt_us": s.gyro_dt_us, "writes": writes})


def level(args):
    """At rest on level ground with the array mounted pitched +1.5° and rolled -0.8°:
    10 Hz PASHR attitudes (with 0.05° noise) and 100 Hz $GYRO lines of bias plus noise, for
    --secs seconds."""
    s = Script(5)
    dev = Device(args.link)
    time.sleep(args.settle)
    # Paced by the clock, not by sleeps: each sample is due 10 ms after the last and stamped
    # with its own instant, so a starved writer sends a burst of correctly stamped samples,
    # as a real IMU behind a busy link does (sleeping 10 ms a sample let the sensor's clock
    # run slower than the host's under load, and the box rightly stopped trusting it).
    start = time.monotonic()
    k = 0
    while k * 0.01 < args.secs:
        wait = start + k * 0.01 - time.monotonic()
        if wait > 0:
            time.sleep(wait)
        s.t_us += 10_000
        body = "GYRO,%d,%.4f,%.4f,%.4f" % (
            s.t_us, 0.02 + s.rng.gauss(0, 0.05), -0.01 + s.rng.gauss(0, 0.05), 0.03 + s.rng.gauss(0, 0.05))
        dev.write(nmea_checksum_line(body))
        # The accelerometer at rest: 1 g up (the specific force along -z).
        dev.write(nmea_checksum_line("ACCEL,%d,0.0000,0.0000,-9.8067" % s.t_us))
        if k % 10 == 0:
            fields = ["R", "120000.000", "%.2f" % (123.0 + s.rng.gauss(0, 0.05)), "T",
                      "%+.2f" % (-0.8 + s.rng.gauss(0, 0.05)), "%+.2f" % (1.5 + s.rng.gauss(0, 0.05)),
                      "+0.00", "0.05", "0.05", "0.10", "1", "1"]
            dev.write((str(ash.ASHRATT("ASH", fields)) + "\r\n").encode())
        if args.garbage and k % 50 == 25 and k // 50 < args.garbage:
            # One line with a wrong checksum, one with a right checksum and a body that
            # does not decode: `level` must count both, not drop them silently.
            dev.write(b"$GYRO,1,0.1,0.2,0.3*00\r\n")
            dev.write(nmea_checksum_line("GYRO,not-a-time,0.1,0.2,0.3"))
        k += 1
    sent = [bytes(dev.sent)]
    dev.pull()
    finish(args, s.expect, sent, {"garbage": args.garbage})


def phases(args):
    """The recording's gyro and raw phases, paced by their log times."""
    from mcap.reader import make_reader

    lines = []
    with open(args.mcap, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages(topics=["/imu/gyro", "/gnss/phase"]):
            lines.append((message.log_time, channel.topic, json.loads(message.data)))
    lines.sort(key=lambda x: x[0])
    t0 = lines[0][0]
    expect = {"/gnss/phase": [], "dropped": []}
    dev = Device(args.link)
    time.sleep(args.settle)
    start = time.monotonic()
    epoch = 0
    for t, topic, body in lines:
        if t - t0 > args.secs * 1e9:
            break
        wait = start + (t - t0) * 1e-9 - time.monotonic()
        if wait > 0:
            time.sleep(wait)
        t_us = t // 1000
        if topic == "/imu/gyro":
            dev.write(nmea_checksum_line("GYRO,%d,%r,%r,%r" % (t_us, body["p_dps"], body["q_dps"], body["r_dps"])))
            continue
        sats = body["satellites"]
        sent = sats[:-1] if epoch == args.drop_epoch else sats
        if epoch == args.duplicate_epoch:
            # Its first satellite again, a cycle off: the box keeps the first.
            again = dict(sats[0], phase_cycles=[p + 1.0 for p in sats[0]["phase_cycles"]])
            sent = [sats[0], again] + sats[1:]
            expect["duplicated"] = t_us
        chunk = bytearray()
        for s in sent:
            chunk += nmea_checksum_line("PHASE,%d,%d,%d,%r,%r,%r,%r" % (
                t_us, len(sats), s["id"], s["azimuth_deg"], s["elevation_deg"],
                s["phase_cycles"][0], s["phase_cycles"][1]))
        dev.write(bytes(chunk))
        (expect["dropped"] if epoch == args.drop_epoch else expect["/gnss/phase"]).append(
            {"t_us": t_us, "satellites": sats})
        epoch += 1
    time.sleep(0.05)
    sent = [bytes(dev.sent)]
    dev.pull()
    finish(args, expect, sent, {"secs": args.secs})


def finish(args, expect, sent, timeline):
    os.makedirs(args.out, exist_ok=True)
    for i, b in enumerate(sent):
        with open(os.path.join(args.out, "sent-%d.bin" % i), "wb") as f:
            f.write(b)
    with open(os.path.join(args.out, "timeline.json"), "w") as f:
        json.dump(timeline, f)
    with open(os.path.join(args.out, "expect.json"), "w") as f:
        json.dump(expect, f)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("mode", choices=["script", "rate", "level", "phases"])
    ap.add_argument("--link", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--secs", type=float, default=10.0)
    ap.add_argument("--settle", type=float, default=0.8)
    ap.add_argument("--gap", type=float, default=1.0)
    ap.add_argument("--garbage", type=int, default=0,
                    help="level: this many bad-checksum and this many undecodable lines")
    ap.add_argument("--mcap", help="phases: the carrier-phase recording to send")
    ap.add_argument("--drop-epoch", type=int, default=-1,
                    help="phases: this epoch (from 0) goes without its last satellite")
    ap.add_argument("--duplicate-epoch", type=int, default=-1,
                    help="phases: this epoch's first satellite is sent twice, the second a cycle off")
    args = ap.parse_args()
    {"script": script, "rate": rate, "level": level, "phases": phases}[args.mode](args)


if __name__ == "__main__":
    sys.exit(main())
