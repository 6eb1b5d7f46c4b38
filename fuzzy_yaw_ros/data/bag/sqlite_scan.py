"""Reading the messages table of rosbag2 sqlite3 files with one ordered query."""

# A damaged file can hold a cell of another type (sqlite3 is dynamically typed):
# cast, a wrong value is then a message that does not decode or a stamp out of order.
SQLITE_COLUMNS = ('CAST(ifnull(topic_id, 0) AS INTEGER), CAST(ifnull(timestamp, 0) AS INTEGER), '
                  "CAST(ifnull(data, X'') AS BLOB)")

BATCH = 4096  # records per list


def sqlite_batches(con, topics, unzip):
    """Yield lists of (topic, t, raw) of one rosbag2 sqlite3 file in receive-time order.

    unzip: a zstd function applied to each message (MESSAGE compression), or None.
    """
    ids = {tid: name for tid, name in con.execute('SELECT id, name FROM topics')
           if name in set(topics)}
    if not ids:
        return
    marks = ','.join('?' * len(ids))
    cur = con.execute(f'SELECT {SQLITE_COLUMNS} FROM messages WHERE topic_id IN ({marks}) '
                      f'ORDER BY timestamp', tuple(ids))
    batch = []
    append = batch.append
    try:  # reader.batched written out: this is the hot path of sqlite3 reading
        for tid, t, raw in cur:
            append((ids[tid], t, unzip(raw) if unzip else raw))
            if len(batch) >= BATCH:
                yield batch
                batch = []
                append = batch.append
    except Exception:
        if batch:  # what was read before the damage first, as reader.batched does
            yield batch
        raise
    if batch:
        yield batch
