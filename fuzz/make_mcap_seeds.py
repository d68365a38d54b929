#!/usr/bin/env python3
"""Makes the small seed inputs of the `mcap` fuzz target (fuzz/corpus/mcap/; run as
`fuzz/make_mcap_seeds.py fuzz/corpus/mcap 3 FILE.mcap...`).

Takes the first N messages of every topic of the given MCAP files (the
tests/fixtures/mcap files and small `rcv-est simulate --format mcap [--ros2]`
logs) and writes them again small enough for libFuzzer (a few KiB):
uncompressed chunks without CRCs (so that mutations reach the record and
message decoders instead of failing a CRC), zstd and lz4 chunks, and no
chunks at all. Needs PyPI `mcap`.

    fuzz/make_mcap_seeds.py OUT_DIR N FILE.mcap...
"""
import os
import sys

from mcap.reader import make_reader
from mcap.writer import CompressionType, IndexType, Writer

VARIANTS = {
    "plain": dict(compression=CompressionType.NONE, enable_crcs=False,
                  index_types=IndexType.NONE, use_statistics=False,
                  use_summary_offsets=False, repeat_channels=False,
                  repeat_schemas=False),
    "plain-summary": dict(compression=CompressionType.NONE),
    "zstd": dict(compression=CompressionType.ZSTD),
    "lz4": dict(compression=CompressionType.LZ4),
    "nochunk": dict(use_chunking=False, enable_crcs=False,
                    index_types=IndexType.NONE, use_statistics=False,
                    use_summary_offsets=False),
}


def main():
    out, n, files = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
    os.makedirs(out, exist_ok=True)
    for path in files:
        with open(path, "rb") as f:
            msgs = {}
            for schema, channel, message in make_reader(f).iter_messages():
                lst = msgs.setdefault(channel.topic, [])
                if len(lst) < n:
                    lst.append((schema, channel, message))
        base = os.path.splitext(os.path.basename(path))[0]
        for name, kw in VARIANTS.items():
            dst = os.path.join(out, f"seed-{base}-{name}.mcap")
            with open(dst, "wb") as g:
                w = Writer(g, **kw)
                w.start("", "make_mcap_seeds")
                schemas, chans = {}, {}
                for topic, lst in msgs.items():
                    schema, channel, _ = lst[0]
                    sid = 0
                    if schema is not None:
                        sid = w.register_schema(schema.name, schema.encoding, schema.data)
                    chans[topic] = w.register_channel(topic, channel.message_encoding, sid)
                # Interleave in log-time order, as a recorder would.
                allm = sorted((m.log_time, t, m) for t, lst in msgs.items() for (_, _, m) in lst)
                for _, topic, m in allm:
                    w.add_message(chans[topic], m.log_time, m.data, m.publish_time, m.sequence)
                w.finish()


if __name__ == "__main__":
    main()
