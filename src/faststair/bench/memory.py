"""Peak bytes of the tensors an operation allocates, on any device."""

from __future__ import annotations

import weakref

import torch
from torch.utils._python_dispatch import TorchDispatchMode


class PeakTensorMemory(TorchDispatchMode):
  """Tracks the live bytes of every tensor storage created inside the ``with`` block.

  Each new storage is counted when an op returns it and released when its last tensor or
  view dies (a finalizer on the storage), so `peak_bytes` is the true high-water mark of
  what the code keeps alive, independent of the device and of allocator caching.
  """

  def __init__(self) -> None:
    super().__init__()
    self.live_bytes = 0
    self.peak_bytes = 0
    self._seen: set[int] = set()

  def ignore(self, *tensors: torch.Tensor) -> PeakTensorMemory:
    """Do not count these (pre-existing inputs) when ops return views of them."""
    for t in tensors:
      self._seen.add(id(t.untyped_storage()))
    return self

  def __torch_dispatch__(self, func, types, args=(), kwargs=None):
    out = func(*args, **(kwargs or {}))
    for t in torch.utils._pytree.tree_leaves(out):
      if isinstance(t, torch.Tensor):
        self._track(t.untyped_storage())
    return out

  def _track(self, storage: torch.UntypedStorage) -> None:
    key = id(storage)
    if key in self._seen:
      return
    self._seen.add(key)
    nbytes = storage.nbytes()
    self.live_bytes += nbytes
    self.peak_bytes = max(self.peak_bytes, self.live_bytes)
    weakref.finalize(storage, self._release, key, nbytes)

  def _release(self, key: int, nbytes: int) -> None:
    self._seen.discard(key)
    self.live_bytes -= nbytes


def resident_bytes() -> int | None:
  """This process's resident set size now [bytes] (Linux's /proc; None elsewhere)."""
  import os

  try:
    with open("/proc/self/statm") as f:
      return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
  except (OSError, ValueError, IndexError):
    return None


def release_freed_memory() -> None:
  """Collect garbage and hand the heap's free pages back to the OS (glibc's ``malloc_trim``),
  so a later `resident_bytes` difference counts new memory, not memory reused from before."""
  import ctypes
  import ctypes.util
  import gc

  gc.collect()
  name = ctypes.util.find_library("c")
  if name is None:
    return
  trim = getattr(ctypes.CDLL(name), "malloc_trim", None)
  if trim is not None:
    trim(0)
