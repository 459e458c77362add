"""One table that maps the class names of other datasets to COCO names."""

from __future__ import annotations

from objnav.coco import is_coco_class

# Pascal VOC, Open Images / ImageNet-style and common spelling variants -> COCO.
ALIASES: dict[str, str] = {
    "tvmonitor": "tv",
    "tv monitor": "tv",
    "monitor": "tv",
    "television": "tv",
    "diningtable": "dining table",
    "table": "dining table",
    "pottedplant": "potted plant",
    "plant": "potted plant",
    "houseplant": "potted plant",
    "sofa": "couch",
    "motorbike": "motorcycle",
    "aeroplane": "airplane",
    "cellphone": "cell phone",
    "mobile phone": "cell phone",
    "phone": "cell phone",
    "wineglass": "wine glass",
    "teddybear": "teddy bear",
    "teddy": "teddy bear",
    "computer mouse": "mouse",
    "computer keyboard": "keyboard",
    "fridge": "refrigerator",
    "hairdrier": "hair drier",
    "hair dryer": "hair drier",
    "laptop computer": "laptop",
    "coffee cup": "cup",
    "mug": "cup",
}


def normalise(name: str) -> str | None:
    """The COCO name for ``name`` (case, underscores and dashes ignored), or None."""
    key = " ".join(name.strip().lower().replace("_", " ").replace("-", " ").split())
    if is_coco_class(key):
        return key
    squeezed = key.replace(" ", "")
    for candidate in (key, squeezed):
        if candidate in ALIASES:
            return ALIASES[candidate]
    return None
