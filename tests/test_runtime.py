"""The CPU process setup the training entry points share."""

import torch

from upn_trl.runtime import configure_cpu, keep_freed_memory


def test_configure_cpu_sets_torch_threads_and_glibc_accepts_the_allocator_settings():
    before = torch.get_num_threads()
    try:
        configure_cpu(1)
        assert torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(before)
    # glibc's mallopt returns 1 on success: this machine's (and CI's) C library is glibc.
    assert keep_freed_memory() is True
