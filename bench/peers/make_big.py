"""Writes a BVH file of at least N bytes by repeating the frame lines of another one
(the header's Frames: count is updated). The same construction as the Rust benches."""
import sys

src, dst, target = sys.argv[1], sys.argv[2], int(sys.argv[3])
text = open(src, newline="").read()
ft = text.index("Frame Time")
data_start = text.index("\n", ft) + 1
head, time_line, data = text[: text.index("Frames:")], text[ft:data_start], text[data_start:]
if not data.endswith("\n"):
    data += "\n"
lines = sum(1 for l in data.splitlines() if l.strip())
copies = -(-target // len(data))
with open(dst, "w", newline="") as f:
    f.write(head + f"Frames: {lines * copies}\n" + time_line + data * copies)
