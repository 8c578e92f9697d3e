#pragma once
namespace oc_client {
// Parse throughput (256x703 8-bit, 512x1000 16-bit) against a memcpy peer, and loopback
// latency simulator send -> client callback. Prints a table on stdout; returns 0.
int RunBench();
}  // namespace oc_client
