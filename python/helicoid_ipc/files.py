"""The files an iceoryx2 prefix leaves on the machine: its shared memory under /dev/shm and
its service and node entries under /tmp/iceoryx2.

iceoryx2 creates a 16-byte management segment per prefix (`<prefix>…global_mgmt` in
/dev/shm) and never removes it; anything else left once no process uses the prefix is what a
process that did not shut down cleanly left behind. Other processes create and remove their
own entries while these functions walk the folders: an entry that vanishes meanwhile is
skipped, never an error.
"""

import os

__all__ = ["IOX_DIRS", "prefix_files", "remove_prefix_files"]

IOX_DIRS = ("/tmp/iceoryx2", "/dev/shm")


def prefix_files(prefix):
    """Sorted paths of the files of `prefix` under /tmp/iceoryx2 and /dev/shm."""
    found = []
    for top in IOX_DIRS:
        # os.walk skips a folder that vanished while it walked (its errors are ignored).
        for dirpath, _dirs, files in os.walk(top):
            found += [os.path.join(dirpath, f) for f in files if f.startswith(prefix)]
    return sorted(found)


def remove_prefix_files(prefix):
    """Removes what `prefix` left under /tmp/iceoryx2 and /dev/shm (the per-prefix management
    segment iceoryx2 never removes, and anything a killed process left), and node folders
    this emptied. Only once no process uses the prefix any more."""
    for path in prefix_files(prefix):
        try:
            os.remove(path)
        except FileNotFoundError:
            pass
        parent = os.path.dirname(path)
        if parent.startswith("/tmp/iceoryx2/nodes/"):
            try:
                os.rmdir(parent)
            except OSError:
                pass
