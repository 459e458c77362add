"""Real annotated photo collections as per-image object lists: COCO JSON, Pascal VOC, YOLO.

Class names go through ``objnav.semantic.names.normalise``; objects whose class has no COCO
name are skipped and counted, so nothing disappears silently.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ElementTree
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from objnav.semantic.corpus import ImageObjects
from objnav.semantic.errors import SemanticError
from objnav.semantic.names import normalise

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp")


@dataclass
class ImportReport:
    images: int = 0
    objects: int = 0
    skipped: Counter[str] = field(default_factory=Counter)  # unknown class name -> count

    def line(self) -> str:
        skipped = sum(self.skipped.values())
        names = ", ".join(f"{n} ({c})" for n, c in sorted(self.skipped.items())[:8])
        return (f"{self.images} images, {self.objects} objects"
                + (f"; skipped {skipped} objects of classes without a COCO name: {names}"
                   if skipped else ""))


def load_coco(path: Path, report: ImportReport | None = None) -> list[ImageObjects]:
    report = report if report is not None else ImportReport()
    try:
        document = json.loads(path.read_text("utf-8"))
    except FileNotFoundError:
        raise SemanticError(f"{path}: no such COCO annotation file") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise SemanticError(f"{path}: not JSON: {err}") from None
    if not isinstance(document, dict) or not {"images", "annotations", "categories"} <= document.keys():
        raise SemanticError(f"{path}: not COCO instances JSON (needs images, annotations, "
                            "categories)")
    try:
        categories = {int(c["id"]): str(c["name"]) for c in document["categories"]}
        names = {int(i["id"]): str(i.get("file_name", i["id"])) for i in document["images"]}
        per_image: dict[int, list[tuple[str, tuple[float, float, float, float]]]] = {
            i: [] for i in sorted(names)}
        for k, annotation in enumerate(document["annotations"]):
            image_id = int(annotation["image_id"])
            raw = categories.get(int(annotation["category_id"]))
            if raw is None:
                raise SemanticError(f"{path}: annotation {k} has unknown category "
                                    f"{annotation['category_id']}")
            x, y, w, h = (float(v) for v in annotation["bbox"])
            name = normalise(raw)
            if name is None:
                report.skipped[raw] += 1
                continue
            per_image.setdefault(image_id, []).append((name, (x, y, x + w, y + h)))
    except (KeyError, TypeError, ValueError) as err:
        raise SemanticError(f"{path}: malformed COCO annotation: {err!r}") from None
    images = []
    for image_id, objects in per_image.items():
        report.images += 1
        report.objects += len(objects)
        images.append(ImageObjects(str(path), names.get(image_id, str(image_id)), tuple(objects)))
    return images


def load_voc(folder: Path, report: ImportReport | None = None) -> list[ImageObjects]:
    report = report if report is not None else ImportReport()
    if not folder.is_dir():
        raise SemanticError(f"{folder}: not a folder of Pascal VOC XML files")
    files = sorted(folder.rglob("*.xml"))
    if not files:
        raise SemanticError(f"{folder}: no .xml annotation files")
    images = []
    for file in files:
        try:
            root = ElementTree.parse(file).getroot()
        except ElementTree.ParseError as err:
            raise SemanticError(f"{file}: not XML: {err}") from None
        if root.tag != "annotation":
            raise SemanticError(f"{file}: not a VOC annotation (root <{root.tag}>)")
        objects = []
        for element in root.iter("object"):
            raw = (element.findtext("name") or "").strip()
            box = element.find("bndbox")
            if box is None or not raw:
                raise SemanticError(f"{file}: an <object> without <name> or <bndbox>")
            try:
                coords = tuple(float(box.findtext(k) or "nan")
                               for k in ("xmin", "ymin", "xmax", "ymax"))
            except ValueError:
                raise SemanticError(f"{file}: <bndbox> of {raw!r} is not numeric") from None
            if any(c != c for c in coords):
                raise SemanticError(f"{file}: <bndbox> of {raw!r} lacks a coordinate")
            name = normalise(raw)
            if name is None:
                report.skipped[raw] += 1
                continue
            objects.append((name, (coords[0], coords[1], coords[2], coords[3])))
        report.images += 1
        report.objects += len(objects)
        image_id = root.findtext("filename") or file.stem
        images.append(ImageObjects(str(file), image_id, tuple(objects)))
    return images


def _image_size(label: Path) -> tuple[int, int] | None:
    from PIL import Image

    folders = [label.parent, label.parent.parent / "images"]
    for folder in folders:
        for suffix in IMAGE_SUFFIXES:
            candidate = folder / f"{label.stem}{suffix}"
            if candidate.exists():
                with Image.open(candidate) as image:
                    return image.size
    return None


def read_names(path: Path) -> list[str]:
    try:
        lines = path.read_text("utf-8").splitlines()
    except FileNotFoundError:
        raise SemanticError(f"{path}: no such class-names file") from None
    names = [line.strip() for line in lines if line.strip()]
    if not names:
        raise SemanticError(f"{path}: no class names in it")
    return names


def load_yolo(folder: Path, names_file: Path, report: ImportReport | None = None) -> list[ImageObjects]:
    """YOLO txt labels (``class cx cy w h``, normalised); boxes are scaled to pixels where the
    image is found beside the label (or in ../images), so that distances rank as in the image."""
    report = report if report is not None else ImportReport()
    names = read_names(names_file)
    if not folder.is_dir():
        raise SemanticError(f"{folder}: not a folder of YOLO label files")
    files = sorted(f for f in folder.rglob("*.txt") if f.resolve() != names_file.resolve())
    if not files:
        raise SemanticError(f"{folder}: no .txt label files")
    images = []
    for file in files:
        size = _image_size(file)
        width, height = size if size else (1, 1)
        objects = []
        for number, line in enumerate(file.read_text("utf-8").splitlines(), 1):
            fields = line.split()
            if not fields:
                continue
            try:
                index = int(fields[0])
                cx, cy, w, h = (float(v) for v in fields[1:5])
                if len(fields) < 5:
                    raise ValueError
            except ValueError:
                raise SemanticError(f"{file}:{number}: expected 'class cx cy w h', got "
                                    f"{line.strip()!r}") from None
            if not 0 <= index < len(names):
                raise SemanticError(f"{file}:{number}: class {index} is not in {names_file} "
                                    f"({len(names)} names)")
            name = normalise(names[index])
            if name is None:
                report.skipped[names[index]] += 1
                continue
            objects.append((name, ((cx - w / 2) * width, (cy - h / 2) * height,
                                   (cx + w / 2) * width, (cy + h / 2) * height)))
        report.images += 1
        report.objects += len(objects)
        images.append(ImageObjects(str(file), file.stem, tuple(objects)))
    return images
