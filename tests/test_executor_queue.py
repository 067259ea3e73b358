"""The process executor hands out a sweep's items by group: one worker keeps to a trial's runs."""

from lavqa_sumo.study.executor import _Queue


def _drain(queue, order):
    """Hand out everything, workers asking in the given repeating order; (worker, index) pairs."""
    last = {}
    out = []
    k = 0
    while queue.left:
        w = order[k % len(order)]
        index, group = queue.take(w, last.get(w))
        last[w] = group
        out.append((w, index))
        k += 1
    return out


def test_without_groups_items_go_out_in_order():
    assert [i for _, i in _drain(_Queue(7, None), [1, 2])] == list(range(7))


def test_a_worker_keeps_to_its_group_and_every_item_goes_out_once():
    groups = [g for g in range(5) for _ in range(4)]  # 5 trials of 4 runs each
    got = _drain(_Queue(len(groups), groups), [1, 2])
    assert sorted(i for _, i in got) == list(range(len(groups)))
    by_group: dict = {}
    for w, i in got:
        by_group.setdefault(groups[i], set()).add(w)
    # every group but the last one (shared at the end, when nothing else is left) is one worker's
    assert sum(len(ws) == 1 for ws in by_group.values()) >= len(by_group) - 1
    # and the groups start in order: the first runs of each worker are of groups 0 and 1
    assert {groups[i] for _, i in got[:2]} == {0, 1}


def test_at_the_end_a_free_worker_helps_with_the_largest_group():
    groups = ["a"] * 6 + ["b"]
    q = _Queue(len(groups), groups)
    assert q.take(1, None) == (0, "a")
    assert q.take(2, None) == (6, "b")  # the first group nobody has
    assert q.take(2, "b")[1] == "a"  # b is done: worker 2 helps with a
