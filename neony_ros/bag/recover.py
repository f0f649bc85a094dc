"""Copy a bag into a new, finished one: how a killed recorder's bag is made whole again.

The reader already reads an unfinished bag (the complete chunks of files without a summary),
but other tools need what a closed writer leaves: ``rosbags`` refuses an MCAP file without a
footer, and ``ros2 bag`` wants metadata.yaml. Copying every readable message, with its log and
publish times, into a new bag through BagWriter gives both. The copy keeps the topics' stored
definitions, hashes and offered QoS; the original is never modified.
"""

from pathlib import Path

from neony_ros.bag.errors import BagError
from neony_ros.bag.reader import BagReader
from neony_ros.bag.writer import BagWriter, DEFAULT_CHUNK_SIZE


def recover(source, output, compression: str = 'none', chunk_size: int = DEFAULT_CHUNK_SIZE,
            progress=None) -> BagReader:
    """Write every readable message of ``source`` into the new bag folder ``output``.

    ``progress(count)`` is called every 10000 messages. Returns the reader of the source (its
    ``notice`` says what was unfinished or damaged; its ``skipped`` lists the damaged chunks
    whose messages are not in the copy). A source and an output that are the same folder is a
    BagError.
    """
    reader = BagReader(source)
    output = Path(output)
    sources = [Path(s).resolve() for s in ([source] if isinstance(source, (str, Path))
                                           else source)]
    if output.resolve() in sources:
        raise BagError(f'{output} is the bag being copied: choose a new folder for the copy.')
    with BagWriter(output, compression=compression, chunk_size=chunk_size,
                   custom_data=_custom_data(reader)) as writer:
        for info in reader.topics.values():
            if not info.definition_encoding:  # an empty ros2msg text is a definition
                raise BagError(f'{info.name} has no message definition in the bag, so the copy '
                               'could not describe it.')
            writer.add_topic(info.name, info.type_name, info.offered_qos,
                             definition=info.definition, type_hash=info.type_hash)
        count = 0
        for topic, data, log_ns, publish_ns in reader.records(skip_damaged=True):
            writer.write(topic, data, log_ns, publish_ns)
            count += 1
            if progress is not None and count % 10000 == 0:
                progress(count)
    return reader


def _custom_data(reader: BagReader) -> dict[str, str]:
    merged: dict[str, str] = {}
    for meta in reader.metadata.values():
        merged.update(meta.custom_data)
    return merged
