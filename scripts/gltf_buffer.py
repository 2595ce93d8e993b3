"""The glTF buffer helpers the example scripts share: one binary buffer,
its buffer views and accessors, written as a data URI.

    from gltf_buffer import Buffer
    gb = Buffer()
    P = b.floats(positions, "VEC3", minmax=True, target=b.ARRAY_BUFFER)
    doc = {..., "buffers": b.buffers(), "bufferViews": b.views, "accessors": b.accessors}
"""
import base64
import struct

COMPONENTS = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}


def f32(x):
    """x rounded to f32, as the file stores it (what min and max must be)."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


class Buffer:
    ARRAY_BUFFER = 34962
    ELEMENT_ARRAY_BUFFER = 34963

    def __init__(self):
        self.data = bytearray()
        self.views = []
        self.accessors = []

    def view(self, b, target=None):
        """A buffer view of bytes `b`, 4-byte aligned; its index."""
        while len(self.data) % 4:
            self.data.append(0)
        o = len(self.data)
        self.data.extend(b)
        self.views.append({"buffer": 0, "byteOffset": o, "byteLength": len(b)})
        if target:
            self.views[-1]["target"] = target
        return len(self.views) - 1

    def _accessor(self, a):
        self.accessors.append(a)
        return len(self.accessors) - 1

    def floats(self, data, ty, minmax=False, target=None):
        """An accessor of f32 `data` of type `ty`, with min and max if asked."""
        n = COMPONENTS[ty]
        v = self.view(struct.pack("<%df" % len(data), *data), target)
        a = {"bufferView": v, "componentType": 5126, "count": len(data) // n, "type": ty}
        if minmax:
            a["min"] = [min(f32(x) for x in data[c::n]) for c in range(n)]
            a["max"] = [max(f32(x) for x in data[c::n]) for c in range(n)]
        return self._accessor(a)

    def ints(self, data, ct, ty, norm=False):
        """A vertex accessor of u8 (5121) or u16 (5123) VEC4 `data`."""
        fmt = {5121: "B", 5123: "H"}[ct]
        v = self.view(struct.pack("<%d%s" % (len(data), fmt), *data), self.ARRAY_BUFFER)
        a = {"bufferView": v, "componentType": ct, "count": len(data) // 4, "type": ty}
        if norm:
            a["normalized"] = True
        return self._accessor(a)

    def indices(self, tri):
        """A u16 index accessor of the triangles `tri`."""
        v = self.view(struct.pack("<%dH" % len(tri), *tri), self.ELEMENT_ARRAY_BUFFER)
        return self._accessor({"bufferView": v, "componentType": 5123, "count": len(tri), "type": "SCALAR"})

    def buffers(self):
        """The glTF `buffers` array: the one buffer as a data URI."""
        uri = "data:application/octet-stream;base64," + base64.b64encode(bytes(self.data)).decode()
        return [{"byteLength": len(self.data), "uri": uri}]
