; Box rearrangement for a humanoid that carries one box at a time.
;
; Boxes stand on the floor at tower locations or on top of each other.
; The robot walks between locations (locomotion), lifts the top box of a
; stack (pickup from the floor, unstack from another box) and sets it down
; (putdown on an empty tower location, stack on a larger box).  The size
; order is a precondition of stack, so every plan obeys the Tower-of-Hanoi
; rule.  Typed STRIPS with positive preconditions only, so that pyperplan,
; Fast Downward and unified-planning's validator all read it.
;
; A location becomes a tower site by being declared (empty ?loc) when no
; box stands on it, or by having a box on its floor; a location that is
; neither (e.g. the robot's start, "origin") can be walked to but never
; holds a box.
(define (domain box-rearrangement)
  (:requirements :strips :typing)
  (:types box location)
  (:predicates
    (robot-at ?loc - location)          ; where the robot stands
    (hand-empty)                        ; the robot holds nothing
    (holding ?box - box)                ; the robot holds ?box
    (on-floor ?box - box ?loc - location) ; ?box stands on the floor at ?loc
    (on ?box - box ?under - box)        ; ?box stands directly on ?under
    (box-at ?box - box ?loc - location) ; ?box is part of the stack at ?loc
    (clear ?box - box)                  ; nothing stands on ?box and it is not held
    (empty ?loc - location)             ; a tower location with no box on its floor
    (smaller ?box - box ?other - box))  ; ?box may stand on ?other

  (:action locomotion
    :parameters (?from - location ?to - location)
    :precondition (robot-at ?from)
    :effect (and (not (robot-at ?from)) (robot-at ?to)))

  (:action pickup
    :parameters (?box - box ?loc - location)
    :precondition (and (robot-at ?loc) (hand-empty) (clear ?box)
                       (on-floor ?box ?loc))
    :effect (and (holding ?box) (empty ?loc)
                 (not (hand-empty)) (not (clear ?box))
                 (not (on-floor ?box ?loc)) (not (box-at ?box ?loc))))

  (:action unstack
    :parameters (?box - box ?under - box ?loc - location)
    :precondition (and (robot-at ?loc) (hand-empty) (clear ?box)
                       (on ?box ?under) (box-at ?box ?loc))
    :effect (and (holding ?box) (clear ?under)
                 (not (hand-empty)) (not (clear ?box))
                 (not (on ?box ?under)) (not (box-at ?box ?loc))))

  (:action putdown
    :parameters (?box - box ?loc - location)
    :precondition (and (robot-at ?loc) (holding ?box) (empty ?loc))
    :effect (and (on-floor ?box ?loc) (box-at ?box ?loc) (clear ?box)
                 (hand-empty)
                 (not (holding ?box)) (not (empty ?loc))))

  (:action stack
    :parameters (?box - box ?under - box ?loc - location)
    :precondition (and (robot-at ?loc) (holding ?box) (clear ?under)
                       (box-at ?under ?loc) (smaller ?box ?under))
    :effect (and (on ?box ?under) (box-at ?box ?loc) (clear ?box)
                 (hand-empty)
                 (not (holding ?box)) (not (clear ?under)))))
