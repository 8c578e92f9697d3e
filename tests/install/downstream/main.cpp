// Builds one autofocus packet with the installed bmsdi and checks the official bytes.
#include <bmsdi/bmsdi.h>

#include <cstdio>
#include <vector>

int main() {
  namespace bmsdi = serdp::bmsdi;
  bmsdi::PacketGroup group;
  group.Add(bmsdi::InstantaneousAutofocus(4));
  const std::vector<std::uint8_t> expected = {0x04, 0x04, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00};
  std::printf("%s\n", bmsdi::ToHex(group.bytes()).c_str());
  return group.bytes() == expected ? 0 : 1;
}
