# A class hypothesis: class identifier (objnav uses the COCO class name) and its score.
string class_id
float64 score
