"""The MCAP writer's memory per chunk, and that packing its chunk indexes changes no byte."""
import gc
import tracemalloc

from mcap.reader import make_reader

from i2c_ros.bag import writer
from i2c_ros.bag.writer import McapRecorder

TOPICS = [f'/topic{i}' for i in range(9)]
PAYLOAD = bytes(range(200))


def _record(path, chunks, per_chunk=5):
    """A bag of ``chunks`` chunks (each flushed by hand) on nine channels."""
    rec = McapRecorder(path, flush_interval=3600.0)
    for topic in TOPICS:
        rec.add_topic(topic, 'std_msgs/msg/Float64MultiArray')
    t = 1_000
    for _ in range(chunks):
        for _ in range(per_chunk):
            for topic in TOPICS:
                t += 1
                rec.write(topic, PAYLOAD, t, t)
        rec.flush()
    return rec


def test_the_file_is_the_one_an_unpacked_writer_writes(tmp_path, monkeypatch):
    packed = _record(tmp_path / 'packed' / 'run.mcap', 30)  # the name is in the metadata
    assert packed.packed_indexes
    packed.close()
    monkeypatch.setattr(writer, 'pack_chunk_indexes', lambda w: False)
    plain = _record(tmp_path / 'plain' / 'run.mcap', 30)
    assert not plain.packed_indexes
    plain.close()
    data = (tmp_path / 'packed' / 'run.mcap').read_bytes()
    assert data == (tmp_path / 'plain' / 'run.mcap').read_bytes()
    with open(tmp_path / 'packed' / 'run.mcap', 'rb') as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert len(summary.chunk_indexes) == summary.statistics.chunk_count == 30
        assert sum(1 for _ in reader.iter_messages()) == 30 * 5 * len(TOPICS)


def test_a_chunk_costs_a_fifth_of_the_libraries_index_objects(tmp_path, monkeypatch):
    def growth(path, chunks=400):
        rec = _record(path, 20)
        gc.collect()
        tracemalloc.start()
        try:
            before = tracemalloc.get_traced_memory()[0]
            for _ in range(chunks):
                for topic in TOPICS:
                    rec.write(topic, PAYLOAD, 10 ** 9, 10 ** 9)
                rec.flush()
            gc.collect()
            per_chunk = (tracemalloc.get_traced_memory()[0] - before) / chunks
        finally:
            tracemalloc.stop()
        rec.close()
        return per_chunk

    packed = growth(tmp_path / 'packed.mcap')
    monkeypatch.setattr(writer, 'pack_chunk_indexes', lambda w: False)
    plain = growth(tmp_path / 'plain.mcap')
    assert packed < 300 < 700 < plain, (packed, plain)


def test_a_writer_it_does_not_know_is_left_as_it_is():
    class Other:
        pass

    assert writer.pack_chunk_indexes(Other()) is False
