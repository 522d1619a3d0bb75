; Reverse a tower of three equally sized boxes: b3 (bottom), b2, b1 (top) at l1
; become b1 (bottom), b2, b3 (top) at l2.  Equal sizes are written as a size
; order in both directions, so any box may stand on any other.
(define (problem reverse-tower)
  (:domain box-rearrangement)
  (:objects
    b1 b2 b3 - box
    l1 l2 l3 origin - location)
  (:init
    (robot-at origin)
    (hand-empty)
    (on-floor b3 l1) (on b2 b3) (on b1 b2)
    (box-at b3 l1) (box-at b2 l1) (box-at b1 l1)
    (clear b1)
    (empty l2) (empty l3)
    (smaller b1 b2) (smaller b2 b1)
    (smaller b1 b3) (smaller b3 b1)
    (smaller b2 b3) (smaller b3 b2))
  (:goal (and (on-floor b1 l2) (on b2 b1) (on b3 b2))))
