#!/usr/bin/env python3
"""`bnr reconstruct` killed while it writes its output (docs/reliability.md, "Files").

usage: cli_kill_mid_write.py BNR WORK_DIR

1. `bnr demo` makes a 384 x 384 input; an earlier output (another EXR) stands at the output path.
2. Each try starts `bnr reconstruct` and sends SIGKILL the moment its temporary output file appears
   (inotify on the folder), or at a random time on other tries.
3. After every kill: the output path holds the earlier output or the complete new one, byte for
   byte (the output is deterministic), and the input files are unchanged.
4. At least one kill must land between the temporary file's creation and the rename (it is left
   behind); the next successful write removes what killed runs left.
Exit 0 when all holds, 1 with the reason otherwise.
"""
import ctypes
import hashlib
import os
import random
import select
import shutil
import signal
import struct
import subprocess
import sys
import time

IN_CREATE = 0x100


def digest(path):
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def temporaries(folder, name):
    return sorted(e for e in os.listdir(folder) if e.startswith("." + name + ".tmp-"))


def main():
    bnr, work = sys.argv[1], sys.argv[2]
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    demo = os.path.join(work, "demo")
    subprocess.run([bnr, "demo", "--size", "384", "--spp", "4", "--out", demo], check=True, stdout=subprocess.DEVNULL)
    inputs = [os.path.join(demo, "input_4.exr"), os.path.join(demo, "gbuffer.exr")]
    input_digests = [digest(p) for p in inputs]
    out_dir = os.path.join(work, "out")
    os.makedirs(out_dir)
    out = os.path.join(out_dir, "frame.exr")
    command = [bnr, "reconstruct", "--input", inputs[0], "--gbuffer", inputs[1], "--spp", "4", "-o", out, "--quiet"]

    # The complete new output, from an uninterrupted run, and the earlier one that stands there.
    subprocess.run(command, check=True)
    new_bytes = open(out, "rb").read()
    earlier = os.path.join(demo, "reference.exr")
    shutil.copyfile(earlier, out)
    earlier_bytes = open(out, "rb").read()
    assert earlier_bytes != new_bytes

    libc = ctypes.CDLL("libc.so.6", use_errno=True)
    fd = libc.inotify_init1(os.O_NONBLOCK)
    if fd < 0 or libc.inotify_add_watch(fd, out_dir.encode(), IN_CREATE) < 0:
        fail("inotify is not available")

    rng = random.Random(14)
    mid_write = 0
    tries = 12
    for t in range(tries):
        shutil.copyfile(earlier, out)
        before = len(temporaries(out_dir, "frame.exr"))
        while select.select([fd], [], [], 0)[0]:
            os.read(fd, 65536)  # events of the copy
        proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        synchronised = t % 3 != 2
        if synchronised:  # kill on the temporary file's creation
            deadline = time.time() + 120
            killed = False
            while not killed and proc.poll() is None and time.time() < deadline:
                if not select.select([fd], [], [], 0.5)[0]:
                    continue
                data = os.read(fd, 65536)
                offset = 0
                while offset < len(data):
                    _, _, _, length = struct.unpack_from("iIII", data, offset)
                    name = data[offset + 16:offset + 16 + length].rstrip(b"\0").decode()
                    offset += 16 + length
                    if name.startswith(".frame.exr.tmp-"):
                        proc.send_signal(signal.SIGKILL)
                        killed = True
                        break
        else:  # a random time within the run
            time.sleep(rng.uniform(0.0, 3.0))
            proc.send_signal(signal.SIGKILL)
        proc.wait()
        now = open(out, "rb").read()
        left = temporaries(out_dir, "frame.exr")
        state = "earlier output" if now == earlier_bytes else "new output" if now == new_bytes else None
        print(f"try {t}: {'on the temporary file' if synchronised else 'at a random time'}, exit {proc.returncode}, "
              f"output: {state or 'CORRUPT'}, temporaries left: {len(left)}")
        if state is None:
            fail(f"try {t}: the output is neither the earlier file nor the complete new one ({len(now)} bytes)")
        if [digest(p) for p in inputs] != input_digests:
            fail(f"try {t}: an input file changed")
        if len(left) > before and state == "earlier output":
            mid_write += 1  # this run died between creating its temporary file and the rename
    print(f"{mid_write} of {tries} kills landed between the temporary file and the rename")
    if mid_write == 0:
        fail("no kill landed mid-write, so nothing was shown")

    # A successful write removes what the killed runs left behind.
    subprocess.run(command, check=True)
    if open(out, "rb").read() != new_bytes:
        fail("the last run did not write the new output")
    left = temporaries(out_dir, "frame.exr")
    if left:
        fail("temporary files of killed runs are still there: " + ", ".join(left))
    print("OK: the output was always the earlier or the complete new file; inputs unchanged; leftovers removed")


if __name__ == "__main__":
    main()
